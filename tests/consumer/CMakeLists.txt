# SPDX-License-Identifier: Apache-2.0
# A program outside fhdenoise that uses it: MODE=package finds an installed fhdenoise
# (CMAKE_PREFIX_PATH), MODE=subdirectory builds it from FHD_SOURCE with add_subdirectory(),
# the engine alone (OpenCL only).
cmake_minimum_required(VERSION 3.18)
project(fhd_consumer LANGUAGES CXX)
set(MODE package CACHE STRING "package or subdirectory")
if(MODE STREQUAL "package")
  find_package(fhdenoise 0.1 REQUIRED COMPONENTS engine io)
  add_executable(read_and_denoise read_and_denoise.cpp)
  target_link_libraries(read_and_denoise PRIVATE fhdenoise::io)
else()
  set(FHD_BUILD_IO OFF CACHE BOOL "")
  add_subdirectory(${FHD_SOURCE} fhdenoise)
endif()
add_executable(denoise_flat denoise_flat.cpp)
target_link_libraries(denoise_flat PRIVATE fhdenoise::engine)
