// SPDX-License-Identifier: Apache-2.0
// SSIM (Gaussian 11x11, sigma 1.5, population covariance, as scikit-image computes it:
// scipy "reflect" borders, 5-pixel border cropped before the mean), PSNR, relMSE, SMAPE.
#include <algorithm>
#include <cmath>
#include <fhd/io/metrics.hpp>

namespace fhd::io {
namespace {

double toSrgb(double v) {
  v = std::clamp(v, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

// scipy.ndimage "reflect": d c b a | a b c d | d c b a.
int reflect(int i, int n) {
  while (i < 0 || i >= n) i = i < 0 ? -i - 1 : 2 * n - i - 1;
  return i;
}

// Separable Gaussian, truncate 3.5 sigma: radius 5 for sigma 1.5.
std::vector<double> blur(const std::vector<double>& a, int w, int h) {
  const int R = 5;
  const double sigma = 1.5;
  double k[2 * R + 1], sum = 0;
  for (int i = -R; i <= R; ++i) sum += k[i + R] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& v : k) v /= sum;
  std::vector<double> t(a.size()), o(a.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -R; i <= R; ++i) s += k[i + R] * a[std::size_t(y) * w + reflect(x + i, w)];
      t[std::size_t(y) * w + x] = s;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -R; i <= R; ++i) s += k[i + R] * t[std::size_t(reflect(y + i, h)) * w + x];
      o[std::size_t(y) * w + x] = s;
    }
  return o;
}

double ssimChannel(const std::vector<double>& X, const std::vector<double>& Y, int w, int h) {
  const double C1 = 0.01 * 0.01, C2 = 0.03 * 0.03;
  std::vector<double> xx(X.size()), yy(X.size()), xy(X.size());
  for (std::size_t i = 0; i < X.size(); ++i)
    xx[i] = X[i] * X[i], yy[i] = Y[i] * Y[i], xy[i] = X[i] * Y[i];
  const auto ux = blur(X, w, h), uy = blur(Y, w, h);
  const auto uxx = blur(xx, w, h), uyy = blur(yy, w, h), uxy = blur(xy, w, h);
  const int pad = 5;
  double sum = 0;
  long long n = 0;
  for (int y = pad; y < h - pad; ++y)
    for (int x = pad; x < w - pad; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      const double vx = uxx[i] - ux[i] * ux[i], vy = uyy[i] - uy[i] * uy[i];
      const double vxy = uxy[i] - ux[i] * uy[i];
      sum += ((2 * ux[i] * uy[i] + C1) * (2 * vxy + C2)) /
             ((ux[i] * ux[i] + uy[i] * uy[i] + C1) * (vx + vy + C2));
      ++n;
    }
  return n ? sum / double(n) : 1.0;
}

}  // namespace

Metrics computeMetrics(const std::vector<float>& xin, const std::vector<float>& r, int w, int h) {
  Metrics m;
  const std::size_t n = std::size_t(w) * h;
  std::vector<double> x(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    bool bad = false;
    for (int c = 0; c < 3; ++c) {
      const float v = xin[3 * i + c];
      bad |= !std::isfinite(v);
      x[3 * i + c] = std::isfinite(v) ? v : 0.0;
    }
    m.nonFinite += bad;
  }
  double se = 0, rel = 0, sm = 0;
  std::vector<double> X[3], Y[3];
  for (int c = 0; c < 3; ++c) X[c].resize(n), Y[c].resize(n);
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      const double a = x[3 * i + c], b = r[3 * i + c];
      const double sa = toSrgb(a), sb = toSrgb(b);
      X[c][i] = sa, Y[c][i] = sb;
      se += (sa - sb) * (sa - sb);
      rel += (a - b) * (a - b) / (b * b + 0.01);
      sm += std::fabs(a - b) / (std::fabs(a) + std::fabs(b) + 0.01);
    }
  const double cnt = double(n) * 3;
  m.psnr = se > 0 ? 10.0 * std::log10(cnt / se) : INFINITY;
  m.relmse = rel / cnt;
  m.smape = sm / cnt;
  for (int c = 0; c < 3; ++c) m.ssim += ssimChannel(X[c], Y[c], w, h) / 3.0;
  return m;
}

}  // namespace fhd::io
