// SPDX-License-Identifier: Apache-2.0
// Scalar reference of kernels/*.cl. Clarity over speed; same float operations as the kernels.
#include "reference/reference.hpp"

#include <algorithm>
#include <cmath>
#include <complex>

namespace fhd {
namespace reference {
using detail::F4;
using detail::luminance;
using cf = std::complex<float>;

void describe(const float* values, int n, const Params& P, float epsAbs, Interval& iv,
              Descriptor& d, bool* nearThreshold, bool drop2) {
  std::vector<float> s(values, values + n);
  std::sort(s.begin(), s.end());
  float sum = 0;
  for (int i = 0; i < n; ++i) sum += values[i];
  // The interval of the first k sorted values, whose sum is `total`: its median and h.
  auto interval = [&](int k, float total, float& med) {
    med = s[k / 2];
    const float mean = total / float(k);
    float h = std::fabs(med - mean);
    h = std::max(h, P.kappa * 0.5f * (s[std::min((3 * k) / 4, k - 1)] - s[k / 4]));
    return std::max(h, epsAbs + P.epsRel * std::fabs(med));
  };
  float med;
  const float h = interval(n, sum, med);
  const float lo = med - h, hi = med + h;
  iv.bound = hi + P.kOut * (hi - lo);
  iv.nearBound = iv.bound;  // (Near with one sample: nothing to leave out)
  const bool loo = P.outlierBound == OutlierBound::LeaveOneOut;
  if ((loo || P.outlierBound == OutlierBound::Near) && n >= 2) {  // less the largest sample
    float med1;
    const float h1 = interval(n - 1, sum - s[n - 1], med1);
    (loo ? iv.bound : iv.nearBound) = (med1 + h1) + P.kOut * ((med1 + h1) - (med1 - h1));
  }
  if (loo && drop2 && n >= 3) {  // less the two largest, where the third is under their bound
    float med2;
    const float h2 = interval(n - 2, sum - (s[n - 2] + s[n - 1]), med2);
    const float b2 = (med2 + h2) + P.kOut * ((med2 + h2) - (med2 - h2));
    if (nearThreshold && near(s[n - 3], b2)) *nearThreshold = true;
    if (s[n - 3] <= b2) iv.bound = b2;
  }
  if (P.outlierBound != OutlierBound::Near) iv.nearBound = iv.bound;
  cf c[5];
  int m = 0;
  const float scale = 6.28318530717958647692f / (hi - lo);
  for (int i = 0; i < n; ++i) {
    const float v = values[i];
    if (v < lo || v > hi) continue;
    const float th = (v - lo) * scale;
    const cf z1(std::cos(th), -std::sin(th));
    const cf z2 = z1 * z1;
    c[1] += z1;
    c[2] += z2;
    c[3] += z2 * z1;
    c[4] += z2 * z2;
    ++m;
  }
  for (int k = 1; k <= 4; ++k) c[k] *= 1.0f / float(m);
  const float mag = std::abs(c[1]);
  if (nearThreshold && near(mag, 1e-3f)) *nearThreshold = true;
  const cf u = mag < 1e-3f ? cf(1, 0) : cf(c[1].real() / mag, -c[1].imag() / mag);
  const cf u2 = u * u;
  c[2] *= u2;
  c[3] *= u2 * u;
  c[4] *= u2 * u2;
  if (P.descriptor == DescriptorVariant::Literal) {
    const float sc = 1.0f / std::max(mag, 0.1f);
    d = {0.0f,
         c[2].real() * sc,
         c[2].imag() * sc,
         c[3].real() * sc,
         c[3].imag() * sc,
         c[4].real() * sc,
         c[4].imag() * sc,
         0.0f};
  } else {
    d = {mag, c[2].real(), c[2].imag(), c[3].real(), c[3].imag(), c[4].real(), c[4].imag(), 0.0f};
  }
  iv.lo = lo;
  iv.hi = hi;
  iv.valid = 1;
}

float frameMean(const F4* plane, int W, int H) {
  double s = 0, cnt = 0;
  for (int y = 0; y < H; ++y) {
    float rs = 0, rn = 0;  // per row in float, as row_sums does
    for (int x = 0; x < W; ++x) {
      const F4& v = plane[std::size_t(y) * W + x];
      if (v.w != 0.0f) rs += luminance(v), rn += 1.0f;
    }
    s += rs, cnt += rn;
  }
  return cnt > 0 ? float(s / cnt) : 0.0f;
}

void descriptors(const F4* plane, int W, int H, const Params& P, std::vector<Interval>& intv,
                 std::vector<Descriptor>& desc, const F4* meanOf, const unsigned char* in,
                 Flags* out, const F4* kinds, float kindTol, bool drop2) {
  const float epsAbs = std::max(P.epsAbs * frameMean(meanOf ? meanOf : plane, W, H), 1e-8f);
  const std::size_t n = std::size_t(W) * H;
  intv.assign(n, Interval{});
  desc.assign(n, Descriptor{});
  if (out) out->assign(n, 0);
  float vals[25];
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      int m = 0;
      bool flagged = false;
      for (int t = 0; t < 25; ++t) {
        int xx = x + t % 5 - 2, yy = y + t / 5 - 2;
        if (xx < 0 || xx >= W || yy < 0 || yy >= H) continue;
        const std::size_t q = std::size_t(yy) * W + xx;
        const F4& s = plane[q];
        if (kinds && !detail::kindTakes(kinds[std::size_t(y) * W + x].w, kinds[q].w, kindTol))
          continue;
        if (s.w != 0.0f) vals[m++] = luminance(s), flagged |= in && in[q];
      }
      const std::size_t p = std::size_t(y) * W + x;
      if (m == 0) continue;
      describe(vals, m, P, epsAbs, intv[p], desc[p], &flagged, drop2);
      if (out) (*out)[p] = flagged;
      const F4& c = plane[p];
      intv[p].centre = c.w != 0.0f ? luminance(c) : 0.0f;
    }
}

void demodulate(detail::Prepared& prep) {
  const std::size_t n = std::size_t(prep.width) * prep.height;
  for (std::size_t i = 0; i < n; ++i) {
    const F4 b = prep.planes[i], a = prep.planes[n + i];
    auto safe = [](float c) { return c >= detail::kMinColour ? c : 1.0f; };
    F4 m{safe(a.x), safe(a.y), safe(a.z), 1.0f};
    if (a.w == 0.0f) m = F4{1, 1, 1, 1};
    prep.planes[n + i] = m;
    prep.planes[i] = b.w != 0.0f ? F4{b.x / m.x, b.y / m.y, b.z / m.z, 1.0f} : F4{};
  }
}

namespace {
F4 sumComponents(const detail::Prepared& prep, const std::vector<F4>& planes, std::size_t i,
                 bool& ok) {
  const std::size_t n = std::size_t(prep.width) * prep.height;
  F4 s;
  ok = true;
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
    const auto& e = prep.plan.entries[c];
    if (e.isColour) continue;
    const F4 v = planes[c * n + i];
    const F4 m = e.colour >= 0 ? planes[std::size_t(e.colour) * n + i] : F4{1, 1, 1, 1};
    if (v.w == 0.0f || m.w == 0.0f) ok = false;
    s.x += v.x * m.x, s.y += v.y * m.y, s.z += v.z * m.z, s.w += v.w * m.w;
  }
  return s;
}
}  // namespace

std::vector<F4> residual(const detail::Prepared& prep) {
  const std::size_t n = std::size_t(prep.width) * prep.height;
  std::vector<F4> r(n);
  for (std::size_t i = 0; i < n; ++i) {
    bool ok;
    const F4 s = sumComponents(prep, prep.planes, i, ok);
    const F4 b = prep.beauty[i];
    if (ok && b.w != 0.0f) r[i] = F4{b.x - s.x, b.y - s.y, b.z - s.z, 0.0f};
  }
  return r;
}

std::vector<F4> combine(const detail::Prepared& prep, const std::vector<F4>& f,
                        const std::vector<F4>& res, const Flags* in, Flags* pixels) {
  const std::size_t n = std::size_t(prep.width) * prep.height;
  std::vector<F4> out(n);
  if (pixels) pixels->assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (pixels && in)
      for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) (*pixels)[i] |= (*in)[c * n + i];
    bool ok;
    const F4 s = sumComponents(prep, f, i, ok);
    out[i] = F4{std::max(s.x + res[i].x, 0.0f), std::max(s.y + res[i].y, 0.0f),
                std::max(s.z + res[i].z, 0.0f), 0.0f};
  }
  return out;
}

namespace {
// kernels/common.cl plane_offset: q's distance from p's tangent plane; infinite where q is not
// of p's kind or did not hit.
float planeOffset(const F4& g0p, const F4& g1p, const F4& g0q, const F4& g1q, float kindTol) {
  if (!(std::fabs(g0q.w - g0p.w) <= kindTol && g0q.w > 0.0f)) return INFINITY;
  return std::fabs(
      std::fma(g0p.z, g1q.z - g1p.z, std::fma(g0p.y, g1q.y - g1p.y, g0p.x * (g1q.x - g1p.x))));
}
}  // namespace

std::vector<float> planeBounds(const detail::Prepared& prep, float tauP) {
  const int W = prep.width, H = prep.height;
  std::vector<float> b(std::size_t(W) * H, INFINITY);
  const int lx[4] = {1, 0, 1, 1}, ly[4] = {0, 1, 1, -1};
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t p = std::size_t(y) * W + x;
      float r = INFINITY;  // along the line whose farther neighbour lies nearest the plane
      for (int i = 0; i < 4; ++i) {
        float far = 0.0f;
        for (int s = -1; s <= 1; s += 2) {
          const int xx = x + s * lx[i], yy = y + s * ly[i];
          const std::size_t q = std::size_t(yy) * W + xx;
          far = std::max(far, xx < 0 || xx >= W || yy < 0 || yy >= H
                                  ? 0.0f  // outside the image: no neighbour
                                  : planeOffset(prep.geo0[p], prep.geo1[p], prep.geo0[q],
                                                prep.geo1[q], prep.kindTol));
        }
        r = std::min(r, far);
      }
      const float bound = std::fma(detail::kPlaneResidual, r, tauP * prep.geo1[p].w);
      b[p] = bound * bound;
    }
  return b;
}

F4 orientResult(const F4& b, const F4& a, float ws, bool usable, const F4& oa, float ows, float ow2,
                float ol, float ol2, float ot, float starved, float* t) {
  const float wo = ows + (usable ? 1.0f : 0.0f);
  const F4 m = wo > 0.0f ? F4{b.x + oa.x / wo, b.y + oa.y / wo, b.z + oa.z / wo, 0.0f} : b;
  const float lb =
      ws > 0.0f ? luminance(F4{b.x + a.x / ws, b.y + a.y / ws, b.z + a.z / ws, 0.0f}) : 0.0f;
  const float os = std::max(ows, 1e-30f);
  const float mean = ol / os, var = std::max(ol2 / os - mean * mean, 0.0f);
  const float neff = std::max(ows * ows / std::max(ow2, 1e-30f), 1.0f);
  const float se = std::sqrt(var / neff) + detail::kOrientSeFloor * std::fabs(lb) + 1e-6f;
  const float z = std::fabs(luminance(m) - lb) / se;
  const float tw = std::clamp(ows / detail::kOrientMinWeight - 1.0f, 0.0f, 1.0f);
  const float tz =
      std::clamp((z - detail::kOrientZ0) / (detail::kOrientZ1 - detail::kOrientZ0), 0.0f, 1.0f);
  *t = ws >= starved && ows >= detail::kOrientMinWeight ? ot * tw * tz : 0.0f;
  return m;
}

std::vector<F4> filter(const detail::Prepared& prep, const Params& P,
                       const std::vector<Interval>& intv, const std::vector<Descriptor>& desc,
                       const Flags* in, const Flags* descIn, Flags* out,
                       std::vector<F4>* oriented) {
  const int W = prep.width, H = prep.height, R = P.radius;
  const std::size_t n = std::size_t(W) * H;
  const std::size_t np = prep.plan.entries.size();
  const bool geomOnly = P.similarity == Similarity::Geometry;
  const bool shared = P.descriptorSource == DescriptorSource::Shared;
  const float s = P.scheduleScale, g = P.scheduleGeometry ? s : 1.0f;
  const float tauD2 = (P.tauD * s) * (P.tauD * s), tauN = P.tauN * g, tauX = P.tauX * g;
  const float starved = detail::starvedWeight(P, prep);
  const bool plane = detail::planeTest(P, prep);
  const std::vector<float> pb2 = plane ? planeBounds(prep, P.tauP * g) : std::vector<float>{};
  std::vector<F4> res(n * np);
  if (out) out->assign(n * np, 0);
  std::vector<F4> acc(np), base(np);  // sums of w (v_q - v_p), as every kernel set
  std::vector<float> wsum(np);
  std::vector<char> active(np), flag(np);
  const bool track = out != nullptr;
  const int cover = detail::coverPlane(P, prep);
  const int run = detail::darkRun(P, prep);
  auto flagged = [](const Flags* f, std::size_t i) { return f && (*f)[i]; };
  // The oriented estimate (detail::orientation): its plane's sums beside the box's.
  const int oc = detail::orientPlane(P, prep);
  const float an = 0.5f / (P.orientAcross * P.orientAcross);
  const float at = oc >= 0 ? 0.5f / (P.orientSigma * P.orientSigma) : 0.0f;
  if (oriented) oriented->assign(oc >= 0 ? n : 0, F4{});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t p = std::size_t(y) * W + x;
      const F4 g0p = prep.geo0[p], g1p = prep.geo1[p];
      const F4 op = oc >= 0 ? prep.orient[p] : F4{};
      const bool orient = oc >= 0 && op.z > 0.0f;
      F4 oacc{};
      float ows = 0.0f, ow2 = 0.0f, ol = 0.0f, ol2 = 0.0f;
      for (std::size_t c = 0; c < np; ++c) {
        const F4 v = prep.planes[c * n + p];
        base[c] = v.w != 0.0f ? v : F4{};
        acc[c] = F4{};
        wsum[c] = v.w != 0.0f ? 1.0f : 0.0f;
        active[c] = detail::planeActive(P, prep, c);
        const std::size_t k = shared ? 0 : c;
        if (!geomOnly && intv[k * n + p].valid == 0.0f) active[c] = 0;
        flag[c] = flagged(in, c * n + p);
      }
      // The covered-share test on the glossy light (prepare.hpp coverEdge): p's four
      // neighbours' kinds, -1 outside the image.
      auto kindAt = [&](int xx, int yy) {
        return xx < 0 || xx >= W || yy < 0 || yy >= H ? -1.0f
                                                      : prep.geo0[std::size_t(yy) * W + xx].w;
      };
      const bool covers = cover >= 0 && detail::coverEdge(g0p.w, kindAt(x - 1, y), kindAt(x + 1, y),
                                                          kindAt(x, y - 1), kindAt(x, y + 1));
      // A thin dark line (prepare.hpp darkLine): p's 5x5 cross of the glossy light. Its
      // thresholds compare luminances, whose last bits may differ in the kernels (fused
      // multiply-adds): a comparison near one flags the plane.
      bool lines = false, lineNear = false;
      if (run > 0 && prep.planes[std::size_t(cover) * n + p].w != 0.0f) {
        const float lp = luminance(base[std::size_t(cover)]);
        const float dark = detail::kLineDark * lp + detail::kCoverFloor;
        const float lim = P.coverRatio * lp + detail::kCoverFloor;
        auto lumAt = [&](int dx, int dy) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || xx >= W || yy < 0 || yy >= H) return -1.0f;
          const F4 v = prep.planes[std::size_t(cover) * n + std::size_t(yy) * W + xx];
          if (v.w == 0.0f) return -1.0f;
          const float l = luminance(v);
          lineNear |= near(l, dark) || near(l, lim);
          return l;
        };
        lines = detail::darkLine(lp, run, P.coverRatio, lumAt,
                                 [&](int dx, int dy) { return kindAt(x + dx, y + dy); });
        flag[std::size_t(cover)] |= track && lineNear;
      }
      const float coverLimit =
          covers || lines ? P.coverRatio * luminance(base[std::size_t(cover)]) + detail::kCoverFloor
                          : 0.0f;
      bool geoNear = false;  // a geometric test near: every active plane's value
      if (R > 0)
        for (int yy = std::max(y - R, 0); yy <= std::min(y + R, H - 1); ++yy)
          for (int xx = std::max(x - R, 0); xx <= std::min(x + R, W - 1); ++xx) {
            const std::size_t q = std::size_t(yy) * W + xx;
            if (q == p) continue;
            const F4 g0q = prep.geo0[q];
            if (!detail::kindTakes(g0p.w, g0q.w, prep.kindTol)) continue;
            if (g0p.w != 0.0f) {
              if (prep.hasNormal) {
                float dot = g0p.x * g0q.x + g0p.y * g0q.y + g0p.z * g0q.z;
                const float dn = std::sqrt(std::max(0.0f, 1.0f - dot));
                geoNear |= track && near(dn, tauN);
                if (dn > tauN) continue;
              }
              if (prep.hasVertex) {
                const F4 g1q = prep.geo1[q];
                float dx = float(xx - x), dy = float(yy - y);
                float bound = tauX * g1p.w * (1.0f + std::sqrt(dx * dx + dy * dy));
                float ex = g1q.x - g1p.x, ey = g1q.y - g1p.y, ez = g1q.z - g1p.z;
                const float dist = std::sqrt(ex * ex + ey * ey + ez * ez);
                geoNear |= track && near(dist, bound);
                if (dist > bound) continue;
                if (plane) {  // kernels/common.cl plane_offset's arithmetic
                  const float d = std::fma(g0p.z, ez, std::fma(g0p.y, ey, g0p.x * ex));
                  geoNear |= track && std::isfinite(pb2[p]) && near(d * d, pb2[p]);
                  if (d * d > pb2[p]) continue;
                }
              }
            }
            for (std::size_t c = 0; c < np; ++c) {
              if (!active[c]) continue;
              F4 v = prep.planes[c * n + q];
              if (v.w == 0.0f) continue;
              flag[c] |= flagged(in, c * n + q);
              if (covers && int(c) == cover) {
                // The sample as it comes, before the outlier clamp.
                const float lq = luminance(v);
                flag[c] |= track && g0q.w > g0p.w && near(lq, coverLimit);
                if (detail::coverRefuses(g0p.w, g0q.w, luminance(base[c]), lq, P.coverRatio))
                  continue;
              }
              if (lines && int(c) == cover) {
                const float lq = luminance(v);
                flag[c] |= track && near(lq, coverLimit);
                if (lq > coverLimit) continue;
              }
              float wt = 1.0f;
              if (!geomOnly) {
                const std::size_t k = shared ? 0 : c;
                const Interval& ip = intv[k * n + p];
                const Interval& iq = intv[k * n + q];
                if (iq.valid == 0.0f) continue;
                flag[c] |= flagged(descIn, k * n + p) || flagged(descIn, k * n + q);
                if (ip.lo > iq.hi || iq.lo > ip.hi) continue;
                const Descriptor& dp = desc[k * n + p];
                const Descriptor& dq = desc[k * n + q];
                float d2 = 0;
                for (int i = 0; i < 7; ++i) d2 += (dp[i] - dq[i]) * (dp[i] - dq[i]);
                if (P.weights == Weights::Smooth) {
                  wt = std::exp(-d2 / tauD2);
                } else {
                  flag[c] |= track && near(d2, tauD2);
                  if (d2 > tauD2) continue;
                }
                if (P.outliers != Outliers::None) {
                  const bool inner = std::abs(xx - x) <= detail::kNearBoundReach &&
                                     std::abs(yy - y) <= detail::kNearBoundReach;
                  const float bound = detail::escapedBound(inner ? ip.nearBound : ip.bound, ip.lo,
                                                           ip.hi, g0p.w, P.kOutEscaped);
                  const float lq = shared ? iq.centre : luminance(v);
                  if (lq > bound) {
                    if (P.outliers == Outliers::Reject) continue;
                    const float f = bound / lq;
                    v.x *= f, v.y *= f, v.z *= f;
                  }
                }
              }
              acc[c].x += wt * (v.x - base[c].x), acc[c].y += wt * (v.y - base[c].y),
                  acc[c].z += wt * (v.z - base[c].z);
              wsum[c] += wt;
              if (orient && int(c) == oc) {  // the kernels' arithmetic, without fma
                const float fx = float(xx - x), fy = float(yy - y);
                const float ua = fx * op.x + fy * op.y, ub = fy * op.x - fx * op.y;
                const float arg = ua * ua * an + ub * ub * at;
                const float ow = arg < detail::kOrientCut ? std::exp(-arg) * wt : 0.0f;
                const float lq = luminance(v);
                oacc.x += ow * (v.x - base[c].x), oacc.y += ow * (v.y - base[c].y),
                    oacc.z += ow * (v.z - base[c].z);
                ows += ow, ow2 += ow * ow, ol += ow * lq, ol2 += ow * (lq * lq);
              }
            }
          }
      for (std::size_t c = 0; c < np; ++c) {
        F4 r;
        if (wsum[c] > 0.0f)
          r = F4{base[c].x + acc[c].x / wsum[c], base[c].y + acc[c].y / wsum[c],
                 base[c].z + acc[c].z / wsum[c], wsum[c]};
        res[c * n + p] = r;
        if (out) (*out)[c * n + p] = flag[c] || (geoNear && active[c]);
      }
      if (oriented && oc >= 0) {
        const std::size_t c = std::size_t(oc);
        float t = 0.0f;
        const F4 m = orientResult(base[c], acc[c], wsum[c], prep.planes[c * n + p].w != 0.0f, oacc,
                                  ows, ow2, ol, ol2, op.z, starved, &t);
        (*oriented)[p] = F4{m.x, m.y, m.z, orient && active[c] ? t : 0.0f};
        // The starved test on smooth weights (a sum, not a count) near its threshold.
        if (out && orient && P.weights == Weights::Smooth && near(wsum[c], starved))
          (*out)[c * n + p] = 1;
      }
    }
  return res;
}

namespace {
// stages.cl geometry_agrees.
// *nearThreshold (when given) is set if a test it made is near.
bool geometryAgrees(const detail::Prepared& prep, const F4& g0p, const F4& g1p, const F4& g0q,
                    const F4& g1q, float dist, float tauN, float tauX, float pb2,
                    bool* nearThreshold = nullptr) {
  if (!detail::kindTakes(g0p.w, g0q.w, prep.kindTol)) return false;
  if (g0p.w == 0.0f) return true;
  if (prep.hasNormal) {
    const float dn = 1.0f - (g0p.x * g0q.x + g0p.y * g0q.y + g0p.z * g0q.z);
    if (nearThreshold && near(dn, tauN * tauN)) *nearThreshold = true;
    if (dn > tauN * tauN) return false;
  }
  if (prep.hasVertex) {
    const float ex = g1q.x - g1p.x, ey = g1q.y - g1p.y, ez = g1q.z - g1p.z;
    const float bound = tauX * g1p.w * (1.0f + dist);
    const float d2 = ex * ex + ey * ey + ez * ez;
    if (nearThreshold && near(d2, bound * bound)) *nearThreshold = true;
    if (d2 > bound * bound) return false;
    const float d = std::fma(g0p.z, ez, std::fma(g0p.y, ey, g0p.x * ex));  // the plane test
    if (nearThreshold && std::isfinite(pb2) && near(d * d, pb2)) *nearThreshold = true;
    if (d * d > pb2) return false;
  }
  return true;
}
}  // namespace

std::vector<F4> edgeBlend(const detail::Prepared& prep, const Params& P, const std::vector<F4>& f,
                          Flags* flags) {
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  const std::vector<float> tb = detail::toleranceBlock(P, prep);
  std::vector<F4> out = f;
  const Flags in = flags ? *flags : Flags();
  for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
    const int kind = detail::edgePlane(prep, c);
    if (!kind) continue;
    const float w1 = kind == 2 ? tb[21] : tb[14], w2 = kind == 2 ? tb[22] : tb[15];
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t p = std::size_t(y) * W + x;
        const F4& own = f[c * n + p];
        if (own.w == 0.0f) continue;
        // In the kernel's order: the taps row by row, v_p + sum w (v_q - v_p) / sum w.
        F4 acc{};
        float wsum = 0.0f;
        unsigned char fl = 0;
        for (int t = 0; t < 9; ++t) {
          const int dx = t % 3 - 1, dy = t / 3 - 1, xx = x + dx, yy = y + dy;
          if (xx < 0 || xx >= W || yy < 0 || yy >= H) continue;
          const std::size_t q = std::size_t(yy) * W + xx;
          const F4& v = f[c * n + q];
          if (flags) fl |= in[c * n + q];
          if (v.w == 0.0f) continue;
          const float w = t == 4 ? 1.0f : (dx != 0 && dy != 0 ? w2 : w1);
          acc.x += w * (v.x - own.x), acc.y += w * (v.y - own.y), acc.z += w * (v.z - own.z);
          wsum += w;
        }
        out[c * n + p] =
            F4{own.x + acc.x / wsum, own.y + acc.y / wsum, own.z + acc.z / wsum, own.w};
        if (flags) (*flags)[c * n + p] = fl;
      }
  }
  return out;
}

std::vector<F4> pixelFilter(const detail::Prepared& prep, const Params& P, Flags* flags) {
  const int W = prep.width, H = prep.height;
  const std::size_t n = std::size_t(W) * H;
  const std::vector<float> tb = detail::toleranceBlock(P, prep);
  const float tauN = tb[1], tauX = tb[2], w1 = tb[7], w2 = tb[8], e1 = tb[10], e2 = tb[11];
  const float l1 = tb[12], l2 = tb[13];
  const std::vector<float> pb2 = detail::planeTest(P, prep)
                                     ? planeBounds(prep, tb[17])
                                     : std::vector<float>(std::size_t(W) * H, INFINITY);
  std::vector<F4> out = prep.planes;
  if (flags) flags->assign(out.size(), 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t p = std::size_t(y) * W + x;
      bool nearTest = false;
      float wt[9], wa[9], wl[9];  // wa: the emission's, without the geometric tests; wl: lit
      for (int t = 0; t < 9; ++t) {
        const int dx = t % 3 - 1, dy = t / 3 - 1, xx = x + dx, yy = y + dy;
        wt[t] = wa[t] = wl[t] = 0.0f;
        if (xx < 0 || xx >= W || yy < 0 || yy >= H) continue;
        const std::size_t q = std::size_t(yy) * W + xx;
        const bool diagonal = dx != 0 && dy != 0;
        wa[t] = q == p ? 1.0f : diagonal ? e2 : e1;
        wl[t] = q == p ? 1.0f : diagonal ? l2 : l1;
        if (q == p)
          wt[t] = 1.0f;
        else if (geometryAgrees(prep, prep.geo0[p], prep.geo1[p], prep.geo0[q], prep.geo1[q],
                                diagonal ? float(M_SQRT2) : 1.0f, tauN, tauX, pb2[p],
                                flags ? &nearTest : nullptr))
          wt[t] = diagonal ? w2 : w1;
      }
      for (std::size_t c = 0; c < prep.plan.entries.size(); ++c) {
        const auto& e = prep.plan.entries[c];
        if (!e.isColour && e.level != 3) continue;
        const F4& own = prep.planes[c * n + p];
        const bool lit =
            e.level == 3 && own.w != 0.0f && (own.x > 0.0f || own.y > 0.0f || own.z > 0.0f);
        if (e.level == 3 && P.emissionEdge > 0) {
          auto state = [&](int dx, int dy) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || xx >= W || yy < 0 || yy >= H) return -1;
            const F4& v = prep.planes[c * n + std::size_t(yy) * W + xx];
            if (v.w == 0.0f) return -1;
            return v.x > 0.0f || v.y > 0.0f || v.z > 0.0f ? 1 : 0;
          };
          auto lumAt = [&](int dx, int dy) {
            return detail::luminance(prep.planes[c * n + std::size_t(y + dy) * W + x + dx]);
          };
          const int axis = detail::straightEdge(P.emissionEdge, state, lumAt, prep.samples);
          if (axis > 0) {  // the run's mean, from its first pixel
            F4 acc;
            for (int i = -P.emissionEdge; i <= P.emissionEdge; ++i) {
              const int xx = axis == 1 ? x : x + i, yy = axis == 1 ? y + i : y;
              const F4& v = prep.planes[c * n + std::size_t(yy) * W + xx];
              acc.x += v.x, acc.y += v.y, acc.z += v.z;
            }
            const float len = float(2 * P.emissionEdge + 1);
            out[c * n + p] = F4{acc.x / len, acc.y / len, acc.z / len, 1.0f};
            if (flags) (*flags)[c * n + p] = 0;
            continue;
          }
        }
        const float* w = lit ? wl : e.level == 3 ? wa : wt;
        F4 acc;
        float wsum = 0.0f;
        for (int t = 0; t < 9; ++t) {
          if (w[t] == 0.0f) continue;
          const F4& v = prep.planes[c * n + std::size_t(y + t / 3 - 1) * W + x + t % 3 - 1];
          if (v.w == 0.0f) continue;
          acc.x += w[t] * v.x, acc.y += w[t] * v.y, acc.z += w[t] * v.z;
          wsum += w[t];
        }
        out[c * n + p] = wsum > 0.0f ? F4{acc.x / wsum, acc.y / wsum, acc.z / wsum, 1.0f} : F4{};
        if (flags) (*flags)[c * n + p] = nearTest && e.level != 3;
      }
    }
  return out;
}

detail::Prepared downsample(const detail::Prepared& prep, int F, Flags* flags) {
  std::vector<float> len;
  detail::Prepared low = detail::downsample(prep, F, flags ? &len : nullptr);
  if (flags) {  // every plane of a block whose summed normal is near the length test
    const std::size_t m = len.size(), np = prep.plan.entries.size();
    flags->assign(m * np, 0);
    for (std::size_t p = 0; p < m; ++p)
      if (len[p] != 0.0f && near(len[p], 1e-6f))
        for (std::size_t c = 0; c < np; ++c) (*flags)[c * m + p] = 1;
  }
  return low;
}

void merge(const detail::Prepared& fine, const Params& P, std::vector<F4>& filt, Flags* flags,
           const Flags* coarseIn) {
  const detail::Coarse& co = *fine.coarse;
  const int W = fine.width, H = fine.height, w = co.width, h = co.height, F = co.factor;
  const std::size_t n = std::size_t(W) * H, m = std::size_t(w) * h;
  const std::vector<float> tb = detail::toleranceBlock(P, fine);
  const float tauN = tb[1], tauX = tb[2], starved = tb[9];
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t p = std::size_t(y) * W + x;
      const float fx = (float(x) + 0.5f) / float(F) - 0.5f;
      const float fy = (float(y + fine.rowOffset) + 0.5f) / float(F) - 0.5f;
      const int ix = int(std::floor(fx)), iy = int(std::floor(fy));
      float wt[4];
      bool ok[4];
      std::size_t idx[4];
      bool nearTest = false;
      for (int t = 0; t < 4; ++t) {
        const int qx = ix + (t & 1), qy = iy + (t >> 1);
        wt[t] = 0.0f, ok[t] = false, idx[t] = 0;
        if (qx < 0 || qx >= w || qy < 0 || qy >= h) continue;
        const float ex = std::fabs(fx - float(qx)), ey = std::fabs(fy - float(qy));
        const std::size_t q = std::size_t(qy) * w + qx;
        idx[t] = q;
        wt[t] = (1.0f - ex) * (1.0f - ey);
        ok[t] = geometryAgrees(fine, fine.geo0[p], fine.geo1[p], co.geo0[q], co.geo1[q],
                               float(F) * std::sqrt(ex * ex + ey * ey), tauN, tauX, INFINITY,
                               flags ? &nearTest : nullptr);
      }
      for (std::size_t c = 0; c < fine.plan.entries.size(); ++c) {
        const auto& e = fine.plan.entries[c];
        if (e.isColour || e.level >= 2) continue;
        F4& f = filt[c * n + p];
        const bool blend = f.w < starved && (f.x != 0.0f || f.y != 0.0f || f.z != 0.0f);
        if (e.level != 1 && f.w != 0.0f && !blend) continue;  // kept as it is
        F4 ag, aa;
        float wg = 0.0f, wa = 0.0f;
        bool flag = nearTest;
        for (int t = 0; t < 4; ++t) {
          if (wt[t] == 0.0f) continue;
          const F4& v = co.filt[c * m + idx[t]];
          if (v.w == 0.0f) continue;
          flag |= coarseIn && (*coarseIn)[c * m + idx[t]];
          aa.x += wt[t] * v.x, aa.y += wt[t] * v.y, aa.z += wt[t] * v.z, wa += wt[t];
          if (!ok[t]) continue;
          ag.x += wt[t] * v.x, ag.y += wt[t] * v.y, ag.z += wt[t] * v.z, wg += wt[t];
        }
        if (wa == 0.0f) continue;  // no coarse value here: the filtered one stays
        F4 r = wg > 0.0f ? F4{ag.x / wg, ag.y / wg, ag.z / wg, 0.0f}
                         : F4{aa.x / wa, aa.y / wa, aa.z / wa, 0.0f};
        if (e.level != 1 && f.w != 0.0f) {
          const float a = f.w / starved;
          r = F4{a * f.x + (1.0f - a) * r.x, a * f.y + (1.0f - a) * r.y, a * f.z + (1.0f - a) * r.z,
                 0.0f};
        }
        r.w = 1.0f;
        f = r;
        if (flags) (*flags)[c * n + p] |= flag;
      }
    }
}

}  // namespace reference

namespace {
struct PassOut {
  std::vector<detail::F4> filt, res, out;
  reference::Flags flags;       // per plane and pixel of filt (when tracked)
  reference::Flags pixelFlags;  // per pixel of out
};

// One pass of the reference on one level, as the engine runs it: demodulation, the
// residual, descriptors, filter, the pixel filter of the colour planes, the coarse level's
// result merged in, recombination. With `track`, the values near decisions set are flagged;
// `in` flags the input planes and `coarseIn` the coarse level's result (either may be null).
PassOut referencePass(detail::Prepared& prep, const Params& P, bool track,
                      const reference::Flags* in = nullptr,
                      const reference::Flags* coarseIn = nullptr) {
  using reference::Flags;
  if (prep.plan.demodulateBeauty) reference::demodulate(prep);
  PassOut o;
  o.res = reference::residual(prep);
  const std::size_t n = std::size_t(prep.width) * prep.height;
  const std::size_t np = prep.plan.entries.size();
  // Descriptors of `planes` (or of `shared`), with their flags when tracked.
  auto describeAll = [&](const Params& Q, const detail::Prepared& pr,
                         const std::vector<detail::F4>& planes, const Flags* fin,
                         std::vector<reference::Interval>& intv,
                         std::vector<reference::Descriptor>& desc, Flags& dflags,
                         const std::vector<detail::F4>* meanOf) {
    const bool shared = Q.descriptorSource == DescriptorSource::Shared;
    const std::size_t nd = shared ? 1 : np;
    intv.resize(n * nd);
    desc.resize(n * nd);
    if (track) dflags.assign(n * nd, 0);
    for (std::size_t c = 0; c < nd; ++c) {
      if (!shared && !detail::planeActive(Q, pr, c)) continue;  // never read
      std::vector<reference::Interval> i1;
      std::vector<reference::Descriptor> d1;
      Flags f1;
      const detail::F4* src = shared ? prep.beauty.data() : planes.data() + c * n;
      const detail::F4* mean = meanOf && !shared ? meanOf->data() + c * n : nullptr;
      const unsigned char* fi = fin && !shared ? fin->data() + c * n : nullptr;
      const bool byKind = detail::kindStats(Q, pr, c);  // never with the shared descriptor
      reference::descriptors(src, prep.width, prep.height, Q, i1, d1, mean, fi,
                             track ? &f1 : nullptr, byKind ? prep.geo0.data() : nullptr,
                             prep.kindTol, !shared && detail::leaveOut(Q, pr, c) == 2);
      std::copy(i1.begin(), i1.end(), intv.begin() + c * n);
      std::copy(d1.begin(), d1.end(), desc.begin() + c * n);
      if (track) std::copy(f1.begin(), f1.end(), dflags.begin() + c * n);
    }
  };
  std::vector<reference::Interval> intv;
  std::vector<reference::Descriptor> desc;
  Flags dflags;
  if (P.similarity == Similarity::Full && P.radius > 0)
    describeAll(P, prep, prep.planes, in, intv, desc, dflags, nullptr);
  std::vector<detail::F4> oriented;  // the oriented estimate (detail::orientPlane)
  if (P.radius > 0) {
    o.filt = reference::filter(prep, P, intv, desc, in, track ? &dflags : nullptr,
                               track ? &o.flags : nullptr, &oriented);
  } else {  // the device copies the planes; keep the same validity semantics
    o.filt = prep.planes;
    for (auto& v : o.filt)
      if (v.w == 0.0f) v = detail::F4{};
    if (track) o.flags = in ? *in : Flags(n * np, 0);
  }
  if (detail::pixelFilter(P)) {  // the colour planes, copied through
    Flags pflags;
    const std::vector<detail::F4> pf = reference::pixelFilter(prep, P, track ? &pflags : nullptr);
    for (std::size_t c = 0; c < np; ++c)
      if (prep.plan.entries[c].isColour || prep.plan.entries[c].level == 3) {
        std::copy_n(pf.begin() + c * n, n, o.filt.begin() + c * n);
        if (track) std::copy_n(pflags.begin() + c * n, n, o.flags.begin() + c * n);
      }
  }
  if (prep.coarse) reference::merge(prep, P, o.filt, track ? &o.flags : nullptr, coarseIn);
  if (detail::refinePass(P, prep)) {  // the diffuse light again, on the first pass's result
    const Params P2 = detail::refineParams(P, prep);
    detail::Prepared p2 = detail::shapeOf(prep, 2);
    p2.planes = o.filt, p2.geo0 = prep.geo0, p2.geo1 = prep.geo1;
    std::vector<reference::Interval> intv2(n * np);
    std::vector<reference::Descriptor> desc2(n * np);
    Flags dflags2;
    // eps_abs from the input plane's frame mean, as the first pass's.
    if (P2.similarity == Similarity::Full)
      describeAll(P2, p2, o.filt, track ? &o.flags : nullptr, intv2, desc2, dflags2, &prep.planes);
    Flags f2;
    o.filt =
        reference::filter(p2, P2, intv2, desc2, track ? &o.flags : nullptr,
                          track && !dflags2.empty() ? &dflags2 : nullptr, track ? &f2 : nullptr);
    if (track) o.flags = std::move(f2);
  }
  if (const int oc = detail::orientPlane(P, prep); oc >= 0 && !oriented.empty())
    for (std::size_t i = 0; i < n; ++i) {  // combine.cl orient_blend, after the second pass
      const detail::F4 a = oriented[i];
      if (!(a.w > 0.0f)) continue;
      detail::F4& f = o.filt[std::size_t(oc) * n + i];
      f = detail::F4{f.x + a.w * (a.x - f.x), f.y + a.w * (a.y - f.y), f.z + a.w * (a.z - f.z),
                     f.w};
    }
  if (detail::edgeBlend(P, prep))
    o.filt = reference::edgeBlend(prep, P, o.filt, track ? &o.flags : nullptr);
  o.out = reference::combine(prep, o.filt, o.res, track ? &o.flags : nullptr,
                             track ? &o.pixelFlags : nullptr);
  return o;
}
}  // namespace

namespace reference {
Result denoise(const AovStack& stack, const Params& params, Flags* pixels) {
  validateParams(params);
  const bool track = pixels != nullptr;
  detail::Prepared prep = detail::prepare(stack, params);
  prep.orient = detail::orientation(params, prep);
  Params P = params;  // OutlierBound::Auto resolved by the stack's samples, as the kernels' defines
  P.outlierBound = detail::leaveOneOut(params, prep) ? OutlierBound::LeaveOneOut
                   : detail::nearBound(params, prep) ? OutlierBound::Near
                                                     : OutlierBound::Interval;
  Flags coarseFlags;
  if (detail::coarseLevel(P, prep)) {
    Flags lowIn;
    detail::Prepared low = downsample(prep, P.coarseScale, track ? &lowIn : nullptr);
    const PassOut lo = referencePass(low, detail::coarseParams(P), track, track ? &lowIn : nullptr);
    auto co = std::make_shared<detail::Coarse>();
    co->width = low.width, co->height = low.height, co->factor = P.coarseScale;
    co->filt = lo.filt, co->geo0 = low.geo0, co->geo1 = low.geo1;
    prep.coarse = co;
    coarseFlags = lo.flags;
  }
  PassOut o = referencePass(prep, P, track, nullptr, track && prep.coarse ? &coarseFlags : nullptr);
  Result r;
  detail::fillResult(r, prep, o.filt, o.res, o.out);
  detail::shareUnlitEmission(r, prep, P, detail::emissionLit(P, prep));
  detail::spreadLoneLights(r, prep, P);
  detail::restoreLight(r, prep, P, detail::restoreInput(P, prep));
  detail::restoreGlossy(r, prep, P, detail::glossyInput(P, prep));
  if (pixels) *pixels = std::move(o.pixelFlags);
  return r;
}
}  // namespace reference

Result referenceDenoise(const AovStack& stack, const Params& P) {
  return reference::denoise(stack, P, nullptr);
}

}  // namespace fhd
