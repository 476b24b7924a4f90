# SPDX-License-Identifier: Apache-2.0
# fhdenoise: the engine (fhdenoise::engine, OpenCL only), the EXR/layout layer (fhdenoise::io),
# the command line, the Python module and the tests. Usable on its own, through
# add_subdirectory(), or installed and found with find_package(fhdenoise).
cmake_minimum_required(VERSION 3.18)
project(fhdenoise VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the static libraries link into the Python module

# Top level: everything; inside another project: the libraries alone unless asked.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(_fhd_top ON)
else()
  set(_fhd_top OFF)
endif()
option(FHD_BUILD_IO "Build fhdenoise::io (EXR files and AOV layouts; needs OpenImageIO)" ON)
option(FHD_BUILD_CLI "Build the fhdenoise command line (needs FHD_BUILD_IO and CLI11)" ${_fhd_top})
option(FHD_BUILD_TESTS "Build the tests" ${_fhd_top})
option(FHD_BUILD_PYTHON "Build the Python module (needs pybind11 and numpy)" OFF)
option(FHD_INSTALL "Install the libraries, headers and CMake package" ${_fhd_top})
if((FHD_BUILD_CLI OR FHD_BUILD_PYTHON) AND NOT FHD_BUILD_IO)
  message(FATAL_ERROR "FHD_BUILD_CLI and FHD_BUILD_PYTHON need FHD_BUILD_IO")
endif()

option(FHD_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(FHD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

option(FHD_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only)" OFF)
if(FHD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FHD_FUZZ needs clang: cmake -DCMAKE_CXX_COMPILER=clang++ ...")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

set(FHD_WARNINGS -Wall -Wextra)
include(GNUInstallDirs)

find_package(OpenCL REQUIRED)
find_package(OpenCLHeaders REQUIRED)
find_package(OpenCLHeadersCpp REQUIRED)
find_package(Threads REQUIRED)

# --- fhd/version.h -------------------------------------------------------------------------
set(FHD_GENERATED ${PROJECT_BINARY_DIR}/generated)
configure_file(cmake/version.h.in ${FHD_GENERATED}/include/fhd/version.h @ONLY)

# --- kernels: plain OpenCL C files embedded into the library --------------------------------
file(GLOB FHD_KERNEL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/kernels/*.cl)
set(FHD_EMBEDDED ${FHD_GENERATED}/embedded_kernels.cpp)
add_custom_command(
  OUTPUT ${FHD_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${FHD_EMBEDDED} -DSRC_DIR=${PROJECT_SOURCE_DIR}/kernels
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${FHD_KERNEL_SOURCES} ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels")

# --- engine: knows OpenCL, knows nothing of files ------------------------------------------
add_library(fhd_engine
  engine/src/aov.cpp
  engine/src/device.cpp
  engine/src/denoiser.cpp
  engine/src/prepare.cpp
  engine/src/progressive.cpp
  engine/src/cl/runtime.cpp
  engine/src/reference/reference.cpp
  ${FHD_EMBEDDED})
add_library(fhdenoise::engine ALIAS fhd_engine)
set_target_properties(fhd_engine PROPERTIES OUTPUT_NAME fhdenoise_engine EXPORT_NAME engine)
target_include_directories(fhd_engine
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/engine/include>
         $<BUILD_INTERFACE:${FHD_GENERATED}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/engine/src)
target_compile_definitions(fhd_engine PRIVATE
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)
target_compile_options(fhd_engine PRIVATE ${FHD_WARNINGS})
target_link_libraries(fhd_engine PRIVATE $<BUILD_INTERFACE:OpenCL::HeadersCpp>
                                 PUBLIC OpenCL::OpenCL Threads::Threads)
target_compile_features(fhd_engine PUBLIC cxx_std_17)

# --- io: EXR files and AOV layouts; knows nothing of OpenCL --------------------------------
if(FHD_BUILD_IO)
  find_package(OpenImageIO REQUIRED)
  find_package(OpenEXR REQUIRED)
  find_package(Imath REQUIRED)
  # Debian's OpenImageIO target lists /usr/include/opencv4, which exists only with OpenCV.
  get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
  if(_oiio_inc)
    list(FILTER _oiio_inc EXCLUDE REGEX "opencv4")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")
  endif()
  add_library(fhd_io io/src/exr.cpp io/src/file.cpp io/src/layouts.cpp io/src/metrics.cpp
                     io/src/sequence.cpp)
  add_library(fhdenoise::io ALIAS fhd_io)
  set_target_properties(fhd_io PROPERTIES OUTPUT_NAME fhdenoise_io EXPORT_NAME io)
  target_include_directories(fhd_io PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/io/include>
                                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_options(fhd_io PRIVATE ${FHD_WARNINGS})
  target_link_libraries(fhd_io PUBLIC fhd_engine OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath)
endif()

# --- the command line ----------------------------------------------------------------------
if(FHD_BUILD_CLI)
  find_package(CLI11 REQUIRED)
  # The commit the binary is built from, for --version; refreshed by every build.
  add_custom_target(fhd_commit
    COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${FHD_GENERATED}/fhd_commit.hpp
            -P ${PROJECT_SOURCE_DIR}/cmake/commit.cmake
    BYPRODUCTS ${FHD_GENERATED}/fhd_commit.hpp)
  add_executable(fhdenoise cli/main.cpp cli/app_common.cpp cli/cmd_bench.cpp cli/cmd_denoise.cpp
                           cli/cmd_inspect.cpp)
  target_link_libraries(fhdenoise PRIVATE fhd_io CLI11::CLI11)
  target_include_directories(fhdenoise PRIVATE ${FHD_GENERATED})
  target_compile_options(fhdenoise PRIVATE ${FHD_WARNINGS})
  add_dependencies(fhdenoise fhd_commit)
  # The man page, from the binary's own --help; bash completion that reads the same help.
  set(FHD_MANPAGE ${PROJECT_BINARY_DIR}/fhdenoise.1)
  add_custom_command(OUTPUT ${FHD_MANPAGE}
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fhdenoise> -DVERSION=${PROJECT_VERSION}
            -DOUT=${FHD_MANPAGE} -P ${PROJECT_SOURCE_DIR}/cmake/make_manpage.cmake
    DEPENDS fhdenoise ${PROJECT_SOURCE_DIR}/cmake/make_manpage.cmake
    COMMENT "Writing the man page fhdenoise.1 from --help")
  add_custom_target(fhd_manpage ALL DEPENDS ${FHD_MANPAGE})
  install(TARGETS fhdenoise RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES ${FHD_MANPAGE} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  install(FILES cli/share/fhdenoise.bash
          DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME fhdenoise)
endif()

# --- the Python module ---------------------------------------------------------------------
if(FHD_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# --- install: libraries, headers, CMake package, pkg-config --------------------------------
if(FHD_INSTALL)
  include(CMakePackageConfigHelpers)
  set(FHD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/fhdenoise)
  install(TARGETS fhd_engine EXPORT fhdenoiseEngineTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY engine/include/fhd DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(FILES ${FHD_GENERATED}/include/fhd/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fhd)
  install(EXPORT fhdenoiseEngineTargets NAMESPACE fhdenoise:: DESTINATION ${FHD_CMAKE_DIR})
  if(FHD_BUILD_IO)
    install(TARGETS fhd_io EXPORT fhdenoiseIoTargets
            ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
    install(DIRECTORY io/include/fhd DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
    install(EXPORT fhdenoiseIoTargets NAMESPACE fhdenoise:: DESTINATION ${FHD_CMAKE_DIR})
  endif()
  configure_package_config_file(cmake/fhdenoiseConfig.cmake.in
    ${PROJECT_BINARY_DIR}/fhdenoiseConfig.cmake INSTALL_DESTINATION ${FHD_CMAKE_DIR})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/fhdenoiseConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/fhdenoiseConfig.cmake
                ${PROJECT_BINARY_DIR}/fhdenoiseConfigVersion.cmake DESTINATION ${FHD_CMAKE_DIR})
  configure_file(cmake/fhdenoise.pc.in ${PROJECT_BINARY_DIR}/fhdenoise.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/fhdenoise.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()

if(FHD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FHD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
