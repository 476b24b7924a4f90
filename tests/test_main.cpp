// SPDX-License-Identifier: Apache-2.0
// Catch2's main. Nothing here touches OpenCL: test discovery runs this binary at build time.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
