# SPDX-License-Identifier: Apache-2.0
# The Python module `fhdenoise` (pybind11, numpy): built with -DFHD_BUILD_PYTHON=ON, or as a
# wheel by `pip install .` (scikit-build-core, pyproject.toml).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(fhd_python fhdenoise.cpp)
set_target_properties(fhd_python PROPERTIES OUTPUT_NAME fhdenoise)
target_link_libraries(fhd_python PRIVATE fhd_io)
target_compile_options(fhd_python PRIVATE ${FHD_WARNINGS})
if(SKBUILD)
  install(TARGETS fhd_python LIBRARY DESTINATION .)
endif()
