# SPDX-License-Identifier: Apache-2.0
# libFuzzer harnesses (-DFHD_FUZZ=ON, with clang): the EXR reader and role binding.
# scripts/fuzz.sh MINUTES builds and runs them on the corpus here.
foreach(h fuzz_exr fuzz_layouts)
  add_executable(${h} ${h}.cpp)
  target_link_libraries(${h} PRIVATE fhd_io)
  target_compile_options(${h} PRIVATE -fsanitize=fuzzer)
  target_link_options(${h} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${h} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
endforeach()
