// SPDX-License-Identifier: Apache-2.0
// Links fhdenoise::engine: denoises a noisy flat image on the first OpenCL device and checks
// that the noise went down. Exit 0 when it did.
#include <fhd/version.h>

#include <cmath>
#include <cstdio>
#include <fhd/denoiser.hpp>
#include <random>

int main() {
  fhd::AovStack stack;
  stack.width = 64, stack.height = 48;
  fhd::Plane& beauty = stack.set(fhd::Role::Beauty, 3);
  std::mt19937 rng(1);
  std::exponential_distribution<float> noise(1.0f);  // mean 1, heavy right tail
  for (float& v : beauty.data) v = noise(rng);
  try {
    fhd::Denoiser dn(fhd::selectDevice("cpu"));
    dn.setParams(fhd::Params{});
    dn.commit();
    const fhd::Result r = dn.execute(stack);
    auto spread = [](const std::vector<float>& v) {
      double s = 0, s2 = 0;
      for (float x : v) s += x, s2 += double(x) * x;
      const double m = s / v.size();
      return std::sqrt(s2 / v.size() - m * m);
    };
    const double before = spread(beauty.data), after = spread(r.beauty.data);
    std::printf("fhdenoise %s (headers %s): standard deviation %.3f -> %.3f\n",
                fhd::version().c_str(), FHD_VERSION_STRING, before, after);
    return after < 0.5 * before ? 0 : 1;
  } catch (const fhd::Error& e) {
    std::fprintf(stderr, "denoise_flat: %s\n", e.what());
    return 2;
  }
}
