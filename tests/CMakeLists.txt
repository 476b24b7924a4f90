# SPDX-License-Identifier: Apache-2.0
find_package(Catch2 REQUIRED)
include(CTest)
include(Catch)
