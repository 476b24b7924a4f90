# SPDX-License-Identifier: Apache-2.0
# fhdenoise: one project; targets fhd::engine (library), fhd_io, fhdenoise (CLI), tests.
cmake_minimum_required(VERSION 3.18)
project(fhdenoise VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
add_compile_options(-Wall -Wextra)

option(FHD_BUILD_TESTS "Build the tests" ON)

find_package(OpenCL REQUIRED)
find_package(OpenCLHeaders REQUIRED)
find_package(OpenCLHeadersCpp REQUIRED)
find_package(OpenImageIO REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(Imath REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# Debian's OpenImageIO target lists /usr/include/opencv4, which exists only with OpenCV.
get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
if(_oiio_inc)
  list(FILTER _oiio_inc EXCLUDE REGEX "opencv4")
  set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")
endif()

# --- kernels: plain OpenCL C files embedded into the binary -------------------------------
file(GLOB FHD_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/kernels/*.cl)
set(FHD_EMBEDDED ${CMAKE_BINARY_DIR}/generated/embedded_kernels.cpp)
add_custom_command(
  OUTPUT ${FHD_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${FHD_EMBEDDED} -DSRC_DIR=${CMAKE_SOURCE_DIR}/kernels
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${FHD_KERNEL_SOURCES} ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels")

# --- engine: knows OpenCL, knows nothing of files -----------------------------------------
add_library(fhd_engine
  engine/src/aov.cpp
  engine/src/device.cpp
  engine/src/denoiser.cpp
  engine/src/prepare.cpp
  engine/src/progressive.cpp
  engine/src/cl/runtime.cpp
  engine/src/reference/reference.cpp
  ${FHD_EMBEDDED})
add_library(fhd::engine ALIAS fhd_engine)
target_include_directories(fhd_engine PUBLIC engine/include PRIVATE engine/src)
target_compile_definitions(fhd_engine PRIVATE
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS
  FHD_VERSION="${PROJECT_VERSION}")
target_link_libraries(fhd_engine PRIVATE OpenCL::OpenCL OpenCL::HeadersCpp Threads::Threads)

# --- fhd_io: EXR files and AOV layouts; knows nothing of OpenCL ---------------------------
add_library(fhd_io cli/exr_io.cpp cli/layouts.cpp cli/metrics.cpp cli/sequence.cpp)
target_include_directories(fhd_io PUBLIC cli)
target_link_libraries(fhd_io PUBLIC fhd::engine OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath)
target_compile_definitions(fhd_io PUBLIC FHD_VERSION="${PROJECT_VERSION}")

# The commit the binary is built from, for --version; refreshed by every build.
add_custom_target(fhd_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/fhd_commit.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/commit.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/fhd_commit.hpp)

add_executable(fhdenoise cli/main.cpp cli/app_common.cpp cli/cmd_bench.cpp cli/cmd_denoise.cpp
                         cli/cmd_inspect.cpp)
target_link_libraries(fhdenoise PRIVATE fhd_io CLI11::CLI11)
target_include_directories(fhdenoise PRIVATE ${CMAKE_BINARY_DIR}/generated)
add_dependencies(fhdenoise fhd_commit)
# Where `fhdenoise bench` finds its bundled stack when run outside the source tree.
target_compile_definitions(fhdenoise PRIVATE FHD_SOURCE_DATA="${CMAKE_SOURCE_DIR}/data")

include(GNUInstallDirs)
# The man page, from the binary's own --help; bash completion that reads the same help.
set(FHD_MANPAGE ${CMAKE_BINARY_DIR}/fhdenoise.1)
add_custom_command(OUTPUT ${FHD_MANPAGE}
  COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fhdenoise> -DVERSION=${PROJECT_VERSION}
          -DOUT=${FHD_MANPAGE} -P ${CMAKE_SOURCE_DIR}/cmake/make_manpage.cmake
  DEPENDS fhdenoise ${CMAKE_SOURCE_DIR}/cmake/make_manpage.cmake
  COMMENT "Writing the man page fhdenoise.1 from --help")
add_custom_target(fhd_manpage ALL DEPENDS ${FHD_MANPAGE})
install(TARGETS fhdenoise RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${FHD_MANPAGE} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES cli/share/fhdenoise.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME fhdenoise)

if(FHD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
