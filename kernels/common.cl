// SPDX-License-Identifier: Apache-2.0
// common.cl: prepended to every kernel file. Shared constants and small helpers.
//
// Build-time switches (-D) come from engine/src/prepare.cpp kernelDefines(); defaults here
// let every file build on its own (the build test does exactly that).
#ifndef RADIUS
#define RADIUS 10
#endif
#ifndef NPLANES
#define NPLANES 2
#define PLANE_IS_COLOUR \
  { 0, 1 }
#define PLANE_COLOUR_OF \
  { 1, -1 }
#define PLANE_ACTIVE \
  { 1, 1 }
#define PLANE_LEVEL \
  { 0, 0 }
#define PLANE_EDGE \
  { 1, 1 }
#endif
#ifndef SIM_GEOMETRY
#define SIM_GEOMETRY 0
#endif
#ifndef DESC_LITERAL
#define DESC_LITERAL 0
#endif
#ifndef WEIGHTS_SMOOTH
#define WEIGHTS_SMOOTH 0
#endif
#ifndef OUTLIERS
#define OUTLIERS 1
#endif
#ifndef SHARED_DESC
#define SHARED_DESC 0
#endif
#ifndef HAS_NORMAL
#define HAS_NORMAL 1
#endif
#ifndef HAS_VERTEX
#define HAS_VERTEX 1
#endif
#ifndef TAU_K
#define TAU_K 0.0f  // kinds within this agree (Params::tauH, engine/src/prepare.hpp kindTakes)
#endif
#ifndef HAS_PLANE
#define HAS_PLANE 0  // the plane test (Params::tauP; prepare.cpp planeTest)
#endif
#ifndef OUTLIER_NEAR
#define OUTLIER_NEAR 0  // the near bound (Params::outlierBound Near; prepare.cpp nearBound)
#endif
#ifndef NEAR_REACH
#define NEAR_REACH 2  // its reach each way (prepare.hpp kNearBoundReach)
#endif
#ifndef COVER_PLANE
#define COVER_PLANE -1  // the glossy light's plane for the covered-share test, -1: none
#endif
#ifndef COVER_RATIO
#define COVER_RATIO 32.0f  // Params::coverRatio
#endif
#ifndef DARK_RUN
#define DARK_RUN 0  // Params::darkRun where it applies (prepare.cpp darkRun), 0: none
#endif
#ifndef EMIT_EDGE
#define EMIT_EDGE 0  // Params::emissionEdge with the emission's pixel filter, 0: none
#endif
// How far across a light's straight edge the runs are looked for, and how even a lit one
// is (engine/src/prepare.hpp kEdgeReach, kEdgeEven).
#define EDGE_REACH 2
#define EDGE_EVEN 1.25f
// From EDGE_SPREAD_SAMPLES samples per pixel (P_SAMPLES) the pixel's own run holds one share
// of the light: its variance within EDGE_SPREAD times a share's (prepare.hpp
// kEdgeSpreadSamples, kEdgeSpread).
#define EDGE_SPREAD_SAMPLES 2
#define EDGE_SPREAD 3.0f
#ifndef KEEP_INACTIVE
#define KEEP_INACTIVE 0  // 1: the second pass, which leaves the planes it does not filter alone
#endif

// The tolerance block (engine/src/prepare.cpp toleranceBlock), a __constant float buffer.
#define P_TAU_D 0
#define P_TAU_N 1
#define P_TAU_X 2
#define P_K_OUT 3
#define P_KAPPA 4
#define P_EPS_REL 5
#define P_EPS_ABS 6
// The pixel filter's Gaussian weights at distance 1 and sqrt(2) (1 at its centre).
#define P_PIXEL_W1 7
#define P_PIXEL_W2 8
// Windows accepting fewer samples blend towards the coarse level (Params::starved).
#define P_STARVED 9
// The emission's own pixel filter (Params::emissionSigma), as P_PIXEL_W1 and W2.
#define P_EMIT_W1 10
#define P_EMIT_W2 11
// The same where the pixel's own emission sample is lit (Params::emissionSigmaLight).
#define P_LIGHT_W1 12
#define P_LIGHT_W2 13
// The edge blend across every neighbour (Params::edgeSigma), as P_PIXEL_W1 and W2.
#define P_EDGE_W1 14
#define P_EDGE_W2 15
// The outlier bound's k_out on a pixel of the escaped kind (Params::kOutEscaped), < 0: off.
#define P_K_OUT_ESC 16
// The plane test's tolerance in pixel footprints (Params::tauP), and how many times the
// residual of p's own plane it adds (engine/src/prepare.hpp kPlaneResidual).
#define P_TAU_P 17
// The oriented estimate's Gaussian (engine/src/prepare.hpp orientation): 1 / (2 sigma^2)
// across the structure and along it.
#ifndef ORIENT_PLANE  // the plane with the oriented estimate (prepare.cpp orientPlane), -1: none
#define ORIENT_PLANE -1
#endif
#define P_ORIENT_AN 18
#define P_ORIENT_AT 19
// The stack's samples per pixel (a value, not a define: a new sample count builds no program).
#define P_SAMPLES 20
// The edge blend's weights on the diffuse indirect light at full resolution (plane_edge 2,
// Params::edgeSigmaIndirect).
#define P_EDGEI_W1 21
#define P_EDGEI_W2 22
// Its gates (prepare.hpp kOrientMinWeight, kOrientZ0, kOrientZ1): the oriented weight sum at
// which it starts to count (in full at twice that), and the ramp of the box mean's distance
// from it, in units of its standard error.
#define ORIENT_MIN_WEIGHT 12.0f
#define ORIENT_Z0 1.0f
#define ORIENT_Z1 2.0f
#define ORIENT_SE_FLOOR 1e-2f
// The oriented Gaussian's exponent beyond which a sample is left out (weight below 1.3e-4).
#define ORIENT_CUT 9.0f
#define PLANE_RESIDUAL 4.0f

// Below this a colour channel does not demodulate (engine/src/prepare.hpp kMinColour).
#define MIN_COLOUR 1e-3f
#define TWO_PI 6.28318530717958647692f

__constant int plane_is_colour[NPLANES] = PLANE_IS_COLOUR;
__constant int plane_colour_of[NPLANES] = PLANE_COLOUR_OF;
// Whether this pass filters the plane (engine/src/prepare.cpp planeActive): colour planes
// only with their own photometric tests, and each plane on its own level (full resolution
// or the coarse grid). An inactive plane is copied through.
__constant int plane_active[NPLANES] = PLANE_ACTIVE;
// 0: the plane is filtered at full resolution and starved windows fall back to the coarse
// level; 1: on the coarse level alone; 2: at full resolution alone; 3: by the pixel filter
// alone, without the geometric tests (the emission, stages.cl pixel_filter).
__constant int plane_level[NPLANES] = PLANE_LEVEL;
// Whether the edge blend (stages.cl edge_blend) blends the plane: all but the emission.
__constant int plane_edge[NPLANES] = PLANE_EDGE;

// The reference computes in plain float; contraction into fma would round differently.
#pragma OPENCL FP_CONTRACT OFF

// Whether a pixel of kind kp takes samples from one of kind kq (engine/src/prepare.hpp
// kindTakes): kinds within TAU_K (the same kind, or surfaces of near hit fractions), or, for
// a settled pixel (K + 0.5), the plain kind K it was settled into.
inline float kind_base(float k) { return k - floor(k) >= 0.5f ? floor(k) : k; }
inline int kind_takes(float kp, float kq) { return fabs(kq - kp) <= TAU_K || kq == kind_base(kp); }

// The plane test (docs/algorithm.md, similarity step 4): q's distance from p's tangent plane,
// |n_p . (x_q - x_p)|, at most tau_p s_p + PLANE_RESIDUAL r_p. r_p is how far p's own
// neighbours lie off that plane along the line through p where they lie closest: of the
// four lines (the row, the column, the two diagonals) the one whose farther neighbour is
// nearest, counting only neighbours of p's kind that hit (others: infinitely far; outside the
// image: none). A flat surface has r_p 0; a pixel whose positions scatter (motion blur)
// widens its own bound.
inline float plane_offset(float4 g0p, float4 g1p, float4 g0q, float4 g1q) {
  if (!(fabs(g0q.w - g0p.w) <= TAU_K && g0q.w > 0.0f)) return INFINITY;
  return fabs(fma(g0p.z, g1q.z - g1p.z, fma(g0p.y, g1q.y - g1p.y, g0p.x * (g1q.x - g1p.x))));
}
// The squared bound at pixel (x, y) of float4 guide planes geo0, geo1.
inline float plane_bound2(__global const float4* geo0, __global const float4* geo1, int x, int y,
                          int width, int height, float tau_p) {
  const int p = y * width + x;
  const float4 g0p = geo0[p], g1p = geo1[p];
  float r = INFINITY;
  const int lx[4] = {1, 0, 1, 1}, ly[4] = {0, 1, 1, -1};
  for (int i = 0; i < 4; ++i) {
    float far = 0.0f;
    for (int s = -1; s <= 1; s += 2) {
      const int xx = x + s * lx[i], yy = y + s * ly[i];
      const float d = xx < 0 || xx >= width || yy < 0 || yy >= height
                          ? 0.0f
                          : plane_offset(g0p, g1p, geo0[yy * width + xx], geo1[yy * width + xx]);
      far = fmax(far, d);
    }
    r = fmin(r, far);
  }
  const float b = fma(PLANE_RESIDUAL, r, tau_p * g1p.w);
  return b * b;
}

// The kind of a pixel whose path left the scene after mirror or glass bounces (not settled).
#define KIND_ESCAPED 2.0f

// The outlier bound of pixel p of kind kp, interval [lo, hi] (engine/src/reference escapedBound):
// on the escaped kind at most hi + P_K_OUT_ESC (hi - lo), what a mirror shows being exact.
inline float escaped_bound(float bound, float lo, float hi, float kp, __constant float* P) {
  return kp == KIND_ESCAPED && P[P_K_OUT_ESC] >= 0.0f ? fmin(bound, hi + P[P_K_OUT_ESC] * (hi - lo))
                                                      : bound;
}

// Rec.709 luminance.
inline float lum(float4 v) { return 0.2126f * v.x + 0.7152f * v.y + 0.0722f * v.z; }

// The covered-share test on the glossy light (engine/src/prepare.hpp coverEdge, coverRefuses;
// kCoverTol, kCoverFloor): a partly covered surface pixel whose kind agrees with both
// neighbours in its row or both in its column (kl, kr, ku, kd; -1 outside the image) is at an
// edge, and refuses a sample of a higher kind (a lower hit fraction) whose glossy luminance lq
// exceeds COVER_RATIO times its own lp plus COVER_FLOOR.
#define COVER_TOL 0.0125f
#define COVER_FLOOR 0.01f
inline int cover_edge(float kp, float kl, float kr, float ku, float kd) {
  if (!(kp > 1.0f && kp < 1.5f)) return 0;
  return (fabs(kl - kp) <= COVER_TOL && fabs(kr - kp) <= COVER_TOL) ||
         (fabs(ku - kp) <= COVER_TOL && fabs(kd - kp) <= COVER_TOL);
}
inline int cover_refuses(float kp, float kq, float lp, float lq) {
  return kq > kp && lq > COVER_RATIO * lp + COVER_FLOOR;
}

// A thin dark line of the glossy light (engine/src/prepare.hpp darkLine; kLineDark,
// kLineKind): p's own sample usable (luminance lp), its DARK_RUN neighbours on each side along
// its column (or row) usable and at most LINE_DARK lp + COVER_FLOOR, and its two neighbours on
// one side across above COVER_RATIO lp + COVER_FLOOR with a kind above LINE_KIND. Such a pixel
// refuses every sample above COVER_RATIO lp + COVER_FLOOR. For the naive and tiled filters,
// from the plane and the kinds in global memory.
#define LINE_DARK 2.0f
#define LINE_KIND 1.025f
// Neighbour (x, y)'s luminance, -1 where unusable or outside the image; *k its kind.
inline float line_tap(__global const float4* plane, __global const float4* geo0, int x, int y,
                      int width, int height, float* k) {
  if (x < 0 || x >= width || y < 0 || y >= height) {
    *k = -1.0f;
    return -1.0f;
  }
  const int q = y * width + x;
  *k = geo0[q].w;
  const float4 v = plane[q];
  return v.w != 0.0f ? lum(v) : -1.0f;
}
inline int line_dark_at(__global const float4* plane, __global const float4* geo0, int x, int y,
                        int width, int height, float dark) {
  float k;
  const float l = line_tap(plane, geo0, x, y, width, height, &k);
  return l >= 0.0f && l <= dark;
}
inline int line_bright_at(__global const float4* plane, __global const float4* geo0, int x, int y,
                          int width, int height, float lim) {
  float k;
  const float l = line_tap(plane, geo0, x, y, width, height, &k);
  return l > lim && k > LINE_KIND;
}
inline int dark_line(__global const float4* plane, __global const float4* geo0, int x, int y,
                     int width, int height, float lp) {
  const float dark = LINE_DARK * lp + COVER_FLOOR, lim = COVER_RATIO * lp + COVER_FLOOR;
  int col = 1, row = 1;
  for (int i = 1; i <= DARK_RUN; ++i) {
    col = col && line_dark_at(plane, geo0, x, y - i, width, height, dark) &&
          line_dark_at(plane, geo0, x, y + i, width, height, dark);
    row = row && line_dark_at(plane, geo0, x - i, y, width, height, dark) &&
          line_dark_at(plane, geo0, x + i, y, width, height, dark);
  }
#define BRIGHT(dx, dy) line_bright_at(plane, geo0, x + (dx), y + (dy), width, height, lim)
  col = col && ((BRIGHT(-1, 0) && BRIGHT(-2, 0)) || (BRIGHT(1, 0) && BRIGHT(2, 0)));
  row = row && ((BRIGHT(0, -1) && BRIGHT(0, -2)) || (BRIGHT(0, 1) && BRIGHT(0, 2)));
#undef BRIGHT
  return col || row;
}

// The photometric tests of sample v at q for a pixel with interval ip and descriptor dp
// (docs/algorithm.md, Similarity), as the naive and tiled filters apply them: the weight of
// v, 0 when it is rejected; v is scaled down by the outlier clamp.
inline float desc_dist2(float8 a, float8 b) {
  float8 d = a - b;
  d *= d;
  return d.s0 + d.s1 + d.s2 + d.s3 + d.s4 + d.s5 + d.s6;
}
inline float photometric_weight(float4* v, float4 ip, float8 dp, float4 iq, float8 dq, float tau_d2,
                                float bound) {
  if (iq.w == 0.0f || ip.x > iq.y || iq.x > ip.y) return 0.0f;
  const float d2 = desc_dist2(dp, dq);
  float wt = 1.0f;
#if WEIGHTS_SMOOTH
  wt = exp(-d2 / tau_d2);
#else
  if (d2 > tau_d2) return 0.0f;
#endif
#if OUTLIERS
  // bound: dp.s7 (descriptor.cl), or within p's 5x5 the near bound (OUTLIER_NEAR).
  const float lq = SHARED_DESC ? iq.z : lum(*v);
  if (lq > bound) {
#if OUTLIERS == 1
    return 0.0f;
#else
    *v *= bound / lq;
#endif
  }
#endif
  return wt;
}

// Complex multiply on float2 (re, im).
inline float2 cmul(float2 a, float2 b) {
  return (float2)(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

// The oriented estimate's value and weight (docs/algorithm.md, Oriented estimate; reference.cpp
// orientResult in the same order of operations): b the pixel's own sample (0 if unusable), a
// and ws the box's sums and weight, oa, ows, ow2, ol, ol2 the oriented sums (of w (v - b), w,
// w^2, w l and w l^2 over the accepted samples), ot the host's weight. *t is 0 where the
// window is starved or the oriented weight below ORIENT_MIN_WEIGHT.
inline float4 orient_result(float4 b, float4 a, float ws, int usable, float4 oa, float ows,
                            float ow2, float ol, float ol2, float ot, float starved, float* t) {
  const float wo = ows + (usable ? 1.0f : 0.0f);
  const float4 m = wo > 0.0f ? b + oa / wo : b;
  const float lb = ws > 0.0f ? lum(b + a / ws) : 0.0f;
  const float os = fmax(ows, 1e-30f);
  const float mean = ol / os, var = fmax(ol2 / os - mean * mean, 0.0f);
  const float neff = fmax(ows * ows / fmax(ow2, 1e-30f), 1.0f);
  const float se = sqrt(var / neff) + ORIENT_SE_FLOOR * fabs(lb) + 1e-6f;
  const float z = fabs(lum(m) - lb) / se;
  const float tw = clamp(ows / ORIENT_MIN_WEIGHT - 1.0f, 0.0f, 1.0f);
  const float tz = clamp((z - ORIENT_Z0) / (ORIENT_Z1 - ORIENT_Z0), 0.0f, 1.0f);
  *t = ws >= starved && ows >= ORIENT_MIN_WEIGHT ? ot * tw * tz : 0.0f;
  return m;
}
