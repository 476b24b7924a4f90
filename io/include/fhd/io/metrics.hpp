// SPDX-License-Identifier: Apache-2.0
// Image quality metrics exactly as docs/quality.md defines them (SSIM and PSNR on clamped
// sRGB, relMSE and SMAPE on linear values), for `fhdenoise compare` and --max-error.
#pragma once
#include <string>
#include <vector>

namespace fhd::io {

struct Metrics {
  double ssim = 0, psnr = 0, relmse = 0, smape = 0;
  long long nonFinite = 0;  // pixels of the test image with a non-finite channel
};

// x: the image under test, r: the reference; both width*height RGB, interleaved. Non-finite
// values of x are counted and scored as 0, never skipped.
Metrics computeMetrics(const std::vector<float>& x, const std::vector<float>& r, int width,
                       int height);

}  // namespace fhd::io
