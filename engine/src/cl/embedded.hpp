// SPDX-License-Identifier: Apache-2.0
// The kernels/*.cl files as embedded at build time (cmake/embed_kernels.cmake).
#pragma once
#include <string>
#include <vector>

namespace fhd::cl_detail {

struct EmbeddedKernel {
  const char* file;  // "filter.cl"
  std::string source;
};
const std::vector<EmbeddedKernel>& embeddedKernels();

}  // namespace fhd::cl_detail
