// SPDX-License-Identifier: Apache-2.0
// libFuzzer harness for the EXR reader and what follows it: any bytes as a file, read, view
// layers found, roles bound, stacks built. Only fhd::Error may come out; a crash, a leak, an
// input over the memory limit (-rss_limit_mb) or a slow input (-timeout) is a finding.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fhd/error.hpp>
#include <fhd/io/file.hpp>
#include <string>

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fhd::io::setMaxPixels(std::uint64_t(1) << 22);  // 4 Mpixels: the harness's memory bound
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/dev/shm/fhd_fuzz_exr_" + std::to_string(::getpid()) + ".exr";
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    return 0;
  }
  try {
    fhd::io::LoadedFile l = fhd::io::loadFile(path, {});
    for (const auto& v : l.views) (void)fhd::io::paramsFor(fhd::Params{}, v.binding);
  } catch (const fhd::Error&) {
  }
  return 0;
}
