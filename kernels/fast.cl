// SPDX-License-Identifier: Apache-2.0
// fast.cl: the optimised kernel set. The same filter as descriptor.cl and filter.cl (the
// naive set, kept as the baseline and the agreement check), arranged for SIMD hardware:
// - pack8 repacks the float4 planes into padded structure-of-arrays floats: the 8 pixels a
//   work-item owns load as one float8 at every tap, and the margin of M pixels around the
//   image holds sentinels (geometry kind -1, value -1, luminance +inf), so no tap tests bounds;
// - every work-item computes 8 consecutive pixels of a row in float8 lanes, branch-free; a
//   branch is taken only where all 8 lanes agree (a tap that no lane accepts is skipped);
// - the geometric test runs once per tap and is shared by all planes, which then run one
//   after the other (few live registers per plane);
// - the 25-value sort is a 140-comparator network (tools/gen_sortnet.py), not 240.
//
// Padded layout: PW columns (at least round_up(W, 8) + 2M) by H + 2M rows; pixel (x, y) at
// (y + M) * PW + x + M. PN = PW * (H + 2M) floats per array.
//   G: 8 arrays: kind (1 hit, 0 background, -1 margin), normal xyz, vertex xyz, footprint.
//   V: 3 arrays per plane (r, g, b); r = -1 where the sample is unusable.
//   L: 1 array per descriptor plane: luminance, +inf where unusable.
//   D: 11 arrays per descriptor plane: lo, hi (+inf, -inf for an empty window), centre
//      luminance, D_0..D_6, the outlier bound.

// LD8(p): 8 floats from p, which is only float-aligned. Clang-based compilers (PoCL) take a
// 4-byte-aligned vector type and emit one unaligned load; vload8 is the portable spelling
// (PoCL splits it into pieces in some loops).
#if defined(__clang__) && !defined(FHD_PORTABLE_LOADS)
typedef float float8u __attribute__((ext_vector_type(8), aligned(4)));
#define LD8(p) (*(const __global float8u*)(p))
#else
#define LD8(p) vload8(0, (p))
#endif

// load_px8's float16 loads are two AVX registers; clang says so once per build (-Wpsabi,
// "changes the ABI" of a call that is inlined), on stderr where a user reads it.
#ifdef __clang__
#pragma clang diagnostic ignored "-Wpsabi"
#endif

// ANY8(m): whether any lane of the int8 mask m is set. any() compiles to a chain of branches
// on PoCL (one per lane pair, mispredicted as often as the masks vary); on x86 with AVX one
// movmskps reads the eight sign bits at once.
#if defined(__clang__) && defined(__AVX__) && !defined(FHD_PORTABLE_LOADS)
#define ANY8(m) (__builtin_ia32_movmskps256(as_float8(m)) != 0)
#else
#define ANY8(m) any(m)
#endif

// Descriptor slots: DESC_SLOT[c] is plane c's slot in L and D (-1: not described, as the
// colour planes the filter leaves alone), NDESC the number of slots (engine/src/prepare.cpp).
#ifndef NDESC
#define NDESC 1
#define DESC_SLOT \
  { 0, -1 }
#endif
__constant int desc_slot[NPLANES] = DESC_SLOT;
#define NTAPS ((2 * RADIUS + 1) * (2 * RADIUS + 1))
// The second pass's geometric tests, passed on in T (engine/src/prepare.cpp maskRadius):
// MASK_OUT, the first pass writes those of the taps within this radius; MASK_IN, the second
// pass (of that radius, the geometric tests alone) reads them instead of testing again.
#ifndef MASK_OUT
#define MASK_OUT 0
#endif
#ifndef MASK_IN
#define MASK_IN 0
#endif
#define ARR(base, k) ((base) + (ulong)(k)*PN)

// The descriptor planes' slots in D: lo, hi, the luminance at p, the 7 floats of the
// descriptor, the outlier bound and the near bound (Params::outlierBound Near; else the bound).
#define DESC_SLOTS 12
// Whether tap (dx, dy) takes the near bound: within the pixel's 5x5, with OUTLIER_NEAR.
#define NEAR_TAP(dx, dy) (OUTLIER_NEAR && abs(dx) <= NEAR_REACH && abs(dy) <= NEAR_REACH)

// Sets bit b (0..63) of the lanes of (lo, hi) where the lane mask m is set.
inline void tap_bit(uint8* lo, uint8* hi, int b, int8 m) {
  const uint8 bit = as_uint8(m) & (uint8)(1u << (uint)(b & 31));
  if (b < 32)
    *lo |= bit;
  else
    *hi |= bit;
}

inline float8 lum8(float8 r, float8 g, float8 b) { return 0.2126f * r + 0.7152f * g + 0.0722f * b; }

// 8 pixels of a float4 row from x, split into channels (a plane's last row reads up to 7
// float4 past its end: the buffer has that slack, engine/src/denoiser.cpp fastBuffers).
inline void load_px8(__global const float4* row, float8* r, float8* g, float8* b, float8* w) {
  const float16 a = vload16(0, (__global const float*)row);
  const float16 c = vload16(0, (__global const float*)(row + 4));
  *r = (float8)(a.s048c, c.s048c), *g = (float8)(a.s159d, c.s159d);
  *b = (float8)(a.s26ae, c.s26ae), *w = (float8)(a.s37bf, c.s37bf);
}

// The pixels q of a float4 array, one per lane (each lane's own load), as channels.
inline void gather8(__global const float4* a, int8 q, float8* r, float8* g, float8* b, float8* w) {
  int lq[8];
  float lr[8], lg[8], lb[8], lw[8];
  vstore8(q, 0, lq);
  for (int l = 0; l < 8; ++l) {
    const float4 v = a[lq[l]];
    lr[l] = v.x, lg[l] = v.y, lb[l] = v.z, lw[l] = v.w;
  }
  *r = vload8(0, lr), *g = vload8(0, lg), *b = vload8(0, lb), *w = vload8(0, lw);
}

// The 8 pixels of a float4 row from x0 whose lanes `in` lie inside the image, as channels,
// 0 in the others (which read the row's first pixel instead); `full`: all 8 inside.
inline void px8(__global const float4* row, int x0, int full, int8 in, float8* r, float8* g,
                float8* b, float8* w) {
  if (full) {
    load_px8(row + x0, r, g, b, w);
    return;
  }
  gather8(row, select((int8)(0), (int8)(0, 1, 2, 3, 4, 5, 6, 7) + x0, in), r, g, b, w);
  const float8 zero = 0.0f;
  *r = select(zero, *r, in), *g = select(zero, *g, in), *b = select(zero, *b, in);
  *w = select(zero, *w, in);
}

// kind_base of common.cl on 8 kinds: a settled pixel's (K + 0.5) plain kind K.
inline float8 kind_base8(float8 k) { return select(k, floor(k), k - floor(k) >= 0.5f); }

// One work-item per 8 padded pixels of a row (PW is a multiple of 8).
__kernel void pack8(__global const float4* planes, __global const float4* beauty,
                    __global const float4* geo0, __global const float4* geo1, __global float* G,
                    __global float* V, __global float* L, int W, int H, int M, int PW, int PH,
                    ulong PN) {
  const int px0 = get_global_id(0) * 8, py = get_global_id(1);
  if (px0 >= PW || py >= PH) return;
  const ulong o = (ulong)py * PW + px0;
  const int x0 = px0 - M, y = py - M, npix = W * H;
  const int rowIn = y >= 0 && y < H;
  const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7) + x0;
  const int8 in = (lane >= 0) & (lane < W) & (int8)(rowIn ? -1 : 0);
  const int full = rowIn && x0 >= 0 && x0 + 8 <= W;
  const int p = rowIn ? y * W : 0;  // the row's first pixel
  const float8 none = -1.0f, inf = INFINITY;
  float8 r, g, b, w;
#if !KEEP_INACTIVE
  px8(geo0 + p, x0, full, in, &r, &g, &b, &w);
  vstore8(select(none, w, in), 0, ARR(G, 0) + o);  // the kind, -1 outside
  vstore8(r, 0, ARR(G, 1) + o);
  vstore8(g, 0, ARR(G, 2) + o);
  vstore8(b, 0, ARR(G, 3) + o);
  px8(geo1 + p, x0, full, in, &r, &g, &b, &w);
  vstore8(r, 0, ARR(G, 4) + o);
  vstore8(g, 0, ARR(G, 5) + o);
  vstore8(b, 0, ARR(G, 6) + o);
  vstore8(w, 0, ARR(G, 7) + o);
#endif
  for (int c = 0; c < NPLANES; ++c) {
#if KEEP_INACTIVE
    // The second pass: the guides are the first's, and only its planes are read.
    if (!plane_active[c]) continue;
#endif
    px8(planes + c * npix + p, x0, full, in, &r, &g, &b, &w);
    const int8 ok = w != 0.0f;
    vstore8(select(none, r, ok), 0, ARR(V, 3 * c) + o);
    vstore8(select(none, g, ok), 0, ARR(V, 3 * c + 1) + o);
    vstore8(select(none, b, ok), 0, ARR(V, 3 * c + 2) + o);
#if !SHARED_DESC || KEEP_INACTIVE
    if (desc_slot[c] >= 0) vstore8(select(inf, lum8(r, g, b), ok), 0, ARR(L, desc_slot[c]) + o);
#endif
  }
#if SHARED_DESC && !KEEP_INACTIVE
  px8(beauty + p, x0, full, in, &r, &g, &b, &w);
  vstore8(select(inf, lum8(r, g, b), w != 0.0f), 0, ARR(L, 0) + o);
#endif
}

#define CE(a, b)                  \
  {                               \
    const float8 t_ = fmin(a, b); \
    b = fmax(a, b);               \
    a = t_;                       \
  }
// 140 compare-exchanges (tools/gen_sortnet.py)
#define SORT25(a)   \
  CE(a[0], a[1]);   \
  CE(a[2], a[3]);   \
  CE(a[4], a[5]);   \
  CE(a[6], a[7]);   \
  CE(a[8], a[9]);   \
  CE(a[10], a[11]); \
  CE(a[12], a[13]); \
  CE(a[14], a[15]); \
  CE(a[16], a[17]); \
  CE(a[18], a[19]); \
  CE(a[20], a[21]); \
  CE(a[22], a[23]); \
  CE(a[0], a[2]);   \
  CE(a[1], a[3]);   \
  CE(a[4], a[6]);   \
  CE(a[5], a[7]);   \
  CE(a[8], a[10]);  \
  CE(a[9], a[11]);  \
  CE(a[12], a[14]); \
  CE(a[13], a[15]); \
  CE(a[16], a[18]); \
  CE(a[17], a[19]); \
  CE(a[20], a[22]); \
  CE(a[21], a[23]); \
  CE(a[1], a[2]);   \
  CE(a[5], a[6]);   \
  CE(a[9], a[10]);  \
  CE(a[13], a[14]); \
  CE(a[17], a[18]); \
  CE(a[21], a[22]); \
  CE(a[0], a[4]);   \
  CE(a[1], a[5]);   \
  CE(a[2], a[6]);   \
  CE(a[3], a[7]);   \
  CE(a[8], a[12]);  \
  CE(a[9], a[13]);  \
  CE(a[10], a[14]); \
  CE(a[11], a[15]); \
  CE(a[16], a[20]); \
  CE(a[17], a[21]); \
  CE(a[18], a[22]); \
  CE(a[19], a[23]); \
  CE(a[2], a[4]);   \
  CE(a[3], a[5]);   \
  CE(a[10], a[12]); \
  CE(a[11], a[13]); \
  CE(a[18], a[20]); \
  CE(a[19], a[21]); \
  CE(a[1], a[2]);   \
  CE(a[3], a[4]);   \
  CE(a[5], a[6]);   \
  CE(a[9], a[10]);  \
  CE(a[11], a[12]); \
  CE(a[13], a[14]); \
  CE(a[17], a[18]); \
  CE(a[19], a[20]); \
  CE(a[21], a[22]); \
  CE(a[0], a[8]);   \
  CE(a[1], a[9]);   \
  CE(a[2], a[10]);  \
  CE(a[3], a[11]);  \
  CE(a[4], a[12]);  \
  CE(a[5], a[13]);  \
  CE(a[6], a[14]);  \
  CE(a[7], a[15]);  \
  CE(a[16], a[24]); \
  CE(a[4], a[8]);   \
  CE(a[5], a[9]);   \
  CE(a[6], a[10]);  \
  CE(a[7], a[11]);  \
  CE(a[20], a[24]); \
  CE(a[2], a[4]);   \
  CE(a[3], a[5]);   \
  CE(a[6], a[8]);   \
  CE(a[7], a[9]);   \
  CE(a[10], a[12]); \
  CE(a[11], a[13]); \
  CE(a[18], a[20]); \
  CE(a[19], a[21]); \
  CE(a[22], a[24]); \
  CE(a[1], a[2]);   \
  CE(a[3], a[4]);   \
  CE(a[5], a[6]);   \
  CE(a[7], a[8]);   \
  CE(a[9], a[10]);  \
  CE(a[11], a[12]); \
  CE(a[13], a[14]); \
  CE(a[17], a[18]); \
  CE(a[19], a[20]); \
  CE(a[21], a[22]); \
  CE(a[23], a[24]); \
  CE(a[0], a[16]);  \
  CE(a[1], a[17]);  \
  CE(a[2], a[18]);  \
  CE(a[3], a[19]);  \
  CE(a[4], a[20]);  \
  CE(a[5], a[21]);  \
  CE(a[6], a[22]);  \
  CE(a[7], a[23]);  \
  CE(a[8], a[24]);  \
  CE(a[8], a[16]);  \
  CE(a[9], a[17]);  \
  CE(a[10], a[18]); \
  CE(a[11], a[19]); \
  CE(a[12], a[20]); \
  CE(a[13], a[21]); \
  CE(a[14], a[22]); \
  CE(a[15], a[23]); \
  CE(a[4], a[8]);   \
  CE(a[5], a[9]);   \
  CE(a[6], a[10]);  \
  CE(a[7], a[11]);  \
  CE(a[12], a[16]); \
  CE(a[13], a[17]); \
  CE(a[14], a[18]); \
  CE(a[15], a[19]); \
  CE(a[20], a[24]); \
  CE(a[2], a[4]);   \
  CE(a[3], a[5]);   \
  CE(a[6], a[8]);   \
  CE(a[7], a[9]);   \
  CE(a[10], a[12]); \
  CE(a[11], a[13]); \
  CE(a[14], a[16]); \
  CE(a[15], a[17]); \
  CE(a[18], a[20]); \
  CE(a[19], a[21]); \
  CE(a[22], a[24]); \
  CE(a[1], a[2]);   \
  CE(a[3], a[4]);   \
  CE(a[5], a[6]);   \
  CE(a[7], a[8]);   \
  CE(a[9], a[10]);  \
  CE(a[11], a[12]); \
  CE(a[13], a[14]); \
  CE(a[15], a[16]); \
  CE(a[17], a[18]); \
  CE(a[19], a[20]); \
  CE(a[21], a[22]); \
  CE(a[23], a[24])

// e^{-i theta} for theta in [0, 2 pi], as (cos, -sin): theta - pi halved to psi in
// [-pi/2, pi/2], Taylor polynomials of degree 11 and 12 there (truncation below 6e-8),
// then the double angle. Within a few float ulps of sincos, at a quarter of its cost.
inline void expi8(float8 theta, float8* re, float8* im) {
  const float8 psi = 0.5f * (theta - 3.14159265358979f), p2 = psi * psi;
  float8 s = mad(p2, -1.0f / 39916800.0f, 1.0f / 362880.0f);
  s = mad(p2, s, -1.0f / 5040.0f);
  s = mad(p2, s, 1.0f / 120.0f);
  s = mad(p2, s, -1.0f / 6.0f);
  s = mad(p2 * psi, s, psi);
  float8 c = mad(p2, 1.0f / 479001600.0f, -1.0f / 3628800.0f);
  c = mad(p2, c, 1.0f / 40320.0f);
  c = mad(p2, c, -1.0f / 720.0f);
  c = mad(p2, c, 1.0f / 24.0f);
  c = mad(p2, c, -0.5f);
  c = mad(p2, c, 1.0f);
  // theta = 2 psi + pi: cos(theta) = -(c^2 - s^2), sin(theta) = -2 s c.
  *re = s * s - c * c;
  *im = 2.0f * s * c;
}

// Descriptor plane k of 8 pixels (docs/algorithm.md, Descriptor), as descriptor() in
// descriptor.cl; with bykind (Params::kindStats) over the taps of each lane's kind (G's kinds,
// kind_takes), the others as unusable.
__kernel void descriptor8(__global const float* L, __global float* D, int k, int W, int H, int M,
                          int PW, ulong PN, float eps_abs, __constant float* P,
                          __global const float* G, int bykind, int drop2) {
  const int x0 = get_global_id(0) * 8, y = get_global_id(1);
  if (x0 >= W || y >= H) return;
  __global const float* lp = ARR(L, k);
  const long o = (long)(y + M) * PW + x0 + M;
  float8 a[25];
  int8 mine[25];  // the taps of the lane's kind
  float8 sum = 0.0f, n = 0.0f;
  const float8 kp = bykind ? LD8(ARR(G, 0) + o) : 0.0f, kb = kind_base8(kp);
#pragma unroll
  for (int t = 0; t < 25; ++t) {
    const long q = o + (t / 5 - 2) * PW + (t % 5 - 2);
    a[t] = LD8(lp + q);
    mine[t] = (int8)(-1);
    if (bykind) {
      const float8 kq = LD8(ARR(G, 0) + q);
      mine[t] = (fabs(kq - kp) <= TAU_K) | (kq == kb);
      a[t] = select((float8)(INFINITY), a[t], mine[t]);
    }
    const int8 fin = a[t] < INFINITY;
    sum += select((float8)(0.0f), a[t], fin);
    n += select((float8)(0.0f), (float8)(1.0f), fin);
  }
  // A window of zeros in every lane (a light that does not reach here) needs no sort, and
  // all its taps share one angle: the same arithmetic as below, without the repeats.
  int8 nonzero = (int8)(0, 1, 2, 3, 4, 5, 6, 7) + x0 >= W;
#pragma unroll
  for (int t = 0; t < 25; ++t) nonzero |= a[t] != 0.0f;
  const int zeros = !ANY8(nonzero);
  float8 med = 0.0f, q1 = 0.0f, q3 = 0.0f;
#if OUTLIER_LOO || OUTLIER_NEAR
  float8 top = 0.0f, med1 = 0.0f, q11 = 0.0f, q31 = 0.0f;  // the window less its largest
#endif
#if OUTLIER_LOO
  // With drop2: less its two largest (their sum top2), and the third largest.
  float8 top2 = 0.0f, med2 = 0.0f, q12 = 0.0f, q32 = 0.0f, third = 0.0f;
#endif
  if (!zeros) {
    SORT25(a);
    const int8 ni = convert_int8(n);
    const int8 im = ni / 2, iq1 = ni / 4, iq3 = min((3 * ni) / 4, ni - 1);
    med = a[0], q1 = a[0], q3 = a[0];
#pragma unroll
    for (int t = 1; t < 25; ++t) {
      med = select(med, a[t], im == t);
      q1 = select(q1, a[t], iq1 == t);
      q3 = select(q3, a[t], iq3 == t);
    }
#if OUTLIER_LOO || OUTLIER_NEAR
    const int8 mi = ni - 1;
    const int8 jm = mi / 2, jq1 = mi / 4, jq3 = min((3 * mi) / 4, mi - 1);
    top = a[0], med1 = a[0], q11 = a[0], q31 = a[0];
#pragma unroll
    for (int t = 1; t < 25; ++t) {
      top = select(top, a[t], mi == t);
      med1 = select(med1, a[t], jm == t);
      q11 = select(q11, a[t], jq1 == t);
      q31 = select(q31, a[t], jq3 == t);
    }
#endif
#if OUTLIER_LOO
    if (drop2) {  // the same for the whole work-group
      const int8 m2 = max(ni - 2, 1);
      const int8 km = m2 / 2, kq1 = m2 / 4, kq3 = min((3 * m2) / 4, m2 - 1);
      float8 s2 = a[0];  // a[n - 2], then a[n - 2] + a[n - 1]
      med2 = a[0], q12 = a[0], q32 = a[0], third = a[0];
#pragma unroll
      for (int t = 1; t < 25; ++t) {
        s2 = select(s2, a[t], m2 == t);
        s2 = select(s2, s2 + a[t], m2 + 1 == t);
        med2 = select(med2, a[t], km == t);
        q12 = select(q12, a[t], kq1 == t);
        q32 = select(q32, a[t], kq3 == t);
        third = select(third, a[t], m2 - 1 == t);
      }
      top2 = s2;
    }
#endif
  }
  const float8 mean = sum / n;
  float8 h = fabs(med - mean);
  h = fmax(h, P[P_KAPPA] * 0.5f * (q3 - q1));
  h = fmax(h, eps_abs + P[P_EPS_REL] * fabs(med));
  const float8 lo = med - h, hi = med + h;
  // The outlier bound (docs/algorithm.md, Descriptor step 6), as describe() in the reference.
  float8 bound = hi + P[P_K_OUT] * (hi - lo);
  // The bound of the samples within the pixel's 5x5 (Params::outlierBound Near): the window
  // less its largest, the leave-one-out bound.
  float8 nbound = bound;
#if OUTLIER_LOO || OUTLIER_NEAR
  {
    const float8 mean1 = (sum - top) / (n - 1.0f);
    float8 h1 = fabs(med1 - mean1);
    h1 = fmax(h1, P[P_KAPPA] * 0.5f * (q31 - q11));
    h1 = fmax(h1, eps_abs + P[P_EPS_REL] * fabs(med1));
    const float8 lo1 = med1 - h1, hi1 = med1 + h1;
    const float8 b1 = select(bound, hi1 + P[P_K_OUT] * (hi1 - lo1), n >= 2.0f);
    if (OUTLIER_NEAR) nbound = b1;
    if (OUTLIER_LOO) bound = b1;
  }
#endif
#if OUTLIER_LOO
  if (drop2) {  // two fireflies in one 5x5: left out where the third is under their bound
    const float8 mean2 = (sum - top2) / fmax(n - 2.0f, 1.0f);
    float8 h2 = fabs(med2 - mean2);
    h2 = fmax(h2, P[P_KAPPA] * 0.5f * (q32 - q12));
    h2 = fmax(h2, eps_abs + P[P_EPS_REL] * fabs(med2));
    const float8 lo2 = med2 - h2, hi2 = med2 + h2;
    const float8 b2 = hi2 + P[P_K_OUT] * (hi2 - lo2);
    bound = select(bound, b2, (n >= 3.0f) & (third <= b2));
  }
#endif

  float8 c1x = 0.0f, c1y = 0.0f, c2x = 0.0f, c2y = 0.0f, c3x = 0.0f, c3y = 0.0f, c4x = 0.0f,
         c4y = 0.0f, m = 0.0f;
  const float8 scale = TWO_PI / (hi - lo);
  float8 re0 = 0.0f, im0 = 0.0f;
  if (zeros) expi8((0.0f - lo) * scale, &re0, &im0);
#pragma unroll
  for (int t = 0; t < 25; ++t) {
    float8 re = re0, im = im0;
    int8 in = (int8)(-1);
    if (!zeros) {
      const float8 v = LD8(lp + o + (t / 5 - 2) * PW + (t % 5 - 2));
      in = mine[t] & (v >= lo && v <= hi);
      expi8((v - lo) * scale, &re, &im);
    }
    const float8 zx = select((float8)(0.0f), re, in), zy = select((float8)(0.0f), im, in);
    const float8 z2x = zx * zx - zy * zy, z2y = zx * zy + zy * zx;
    c1x += zx;
    c1y += zy;
    c2x += z2x;
    c2y += z2y;
    c3x += z2x * zx - z2y * zy;
    c3y += z2x * zy + z2y * zx;
    c4x += z2x * z2x - z2y * z2y;
    c4y += z2x * z2y + z2y * z2x;
    m += select((float8)(0.0f), (float8)(1.0f), in);
  }
  const float8 inv = 1.0f / m;
  c1x *= inv, c1y *= inv, c2x *= inv, c2y *= inv;
  c3x *= inv, c3y *= inv, c4x *= inv, c4y *= inv;
  // Phase removal: u = conj(c1) / |c1|, c'_k = c_k u^k.
  const float8 mag = sqrt(c1x * c1x + c1y * c1y);
  const int8 small = mag < 1e-3f;
  const float8 ux = select(c1x / mag, (float8)(1.0f), small);
  const float8 uy = select(-c1y / mag, (float8)(0.0f), small);
  const float8 u2x = ux * ux - uy * uy, u2y = ux * uy + uy * ux;
  const float8 u3x = u2x * ux - u2y * uy, u3y = u2x * uy + u2y * ux;
  const float8 u4x = u2x * u2x - u2y * u2y, u4y = u2x * u2y + u2y * u2x;
  float8 d[7];
  d[1] = c2x * u2x - c2y * u2y;
  d[2] = c2x * u2y + c2y * u2x;
  d[3] = c3x * u3x - c3y * u3y;
  d[4] = c3x * u3y + c3y * u3x;
  d[5] = c4x * u4x - c4y * u4y;
  d[6] = c4x * u4y + c4y * u4x;
#if DESC_LITERAL
  const float8 s = 1.0f / fmax(mag, 0.1f);
  d[0] = 0.0f;
  for (int j = 1; j < 7; ++j) d[j] *= s;
#else
  d[0] = mag;
#endif
  // Lanes past the right edge or with no usable sample get the empty interval.
  const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7) + x0;
  const int8 empty = (n == 0.0f) | (lane >= W);
  const float8 zero = 0.0f;
  __global float* dk = ARR(D, DESC_SLOTS * k);
  const ulong u = (ulong)o;
  vstore8(select(lo, (float8)(INFINITY), empty), 0, dk + u);
  vstore8(select(hi, (float8)(-INFINITY), empty), 0, dk + PN + u);
  const float8 centre = LD8(lp + o);
  vstore8(select(select(centre, zero, centre == INFINITY), zero, empty), 0, dk + 2 * PN + u);
  for (int j = 0; j < 7; ++j) vstore8(select(d[j], zero, empty), 0, dk + (ulong)(3 + j) * PN + u);
  vstore8(select(bound, zero, empty), 0, dk + 10 * PN + u);
  // Without OUTLIER_NEAR the near bound is the bound (the filter reads it only with it).
  vstore8(select(OUTLIER_NEAR ? nbound : bound, zero, empty), 0, dk + 11 * PN + u);
}

// Writes the lanes of (r, g, b, w) that lie inside the row to out[p .. p + 7].
inline void store_lanes(__global float4* out, int p, int count, float8 r, float8 g, float8 b,
                        float8 w) {
  float lr[8], lg[8], lb[8], lw[8];
  vstore8(r, 0, lr);
  vstore8(g, 0, lg);
  vstore8(b, 0, lb);
  vstore8(w, 0, lw);
  for (int l = 0; l < count; ++l) out[p + l] = (float4)(lr[l], lg[l], lb[l], lw[l]);
}

// Whether the plane (vr, vg, vb) is zero over the whole window of all 8 lanes (a light that
// does not reach here), so that the window averages to zero. Only when every lane's own
// sample is usable: its weight sum is then at least 1 and skipping the taps changes nothing.
inline int zero_window(__global const float* vr, __global const float* vg, __global const float* vb,
                       long o, int PW, int8 usable, int8 lane, int W) {
  if (!all(usable | (lane >= W))) return 0;
  for (int dy = -RADIUS; dy <= RADIUS; ++dy) {
    const long r0 = o + (long)dy * PW - RADIUS;
    int8 nz = (int8)(0);
    for (int j = 0; j < (2 * RADIUS + 15) / 8; ++j)
      nz |= (LD8(vr + r0 + 8 * j) > 0.0f) | (LD8(vg + r0 + 8 * j) > 0.0f) |
            (LD8(vb + r0 + 8 * j) > 0.0f);
    if (ANY8(nz)) return 0;
  }
  return 1;
}

#if PIXEL_FILTER && EMIT_EDGE > 0
// straight_edge of stages.cl on 8 pixels of the emission (the margin's unusable sentinel
// outside the image): col the lanes whose column run takes the edge, row those whose row
// run does and not their column's.
inline void straight_edge8(__global const float* vr, __global const float* vg,
                           __global const float* vb, long o, int PW, __constant float* P, int8* col,
                           int8* row) {
  // con, coff: the column d pixels across (index d + EDGE_REACH) all lit, all unlit; cmin,
  // cmax its smallest and largest luminance; ron, roff, rmin, rmax the rows'; cuse, ruse: the
  // pixel's own column, row usable.
  int8 con[2 * EDGE_REACH + 1], coff[2 * EDGE_REACH + 1];
  int8 ron[2 * EDGE_REACH + 1], roff[2 * EDGE_REACH + 1];
  float8 cmin[2 * EDGE_REACH + 1], cmax[2 * EDGE_REACH + 1];
  float8 rmin[2 * EDGE_REACH + 1], rmax[2 * EDGE_REACH + 1];
  int8 cuse = (int8)(-1), ruse = (int8)(-1);
#pragma unroll
  for (int d = 0; d <= 2 * EDGE_REACH; ++d) {
    con[d] = coff[d] = ron[d] = roff[d] = (int8)(-1);
    cmin[d] = cmax[d] = rmin[d] = rmax[d] = (float8)(0.0f);
  }
#pragma unroll
  for (int dy = -EDGE_REACH; dy <= EDGE_REACH; ++dy)
#pragma unroll
    for (int dx = -EDGE_REACH; dx <= EDGE_REACH; ++dx) {
      const int incol = abs(dy) <= EMIT_EDGE, inrow = abs(dx) <= EMIT_EDGE;
      if (!incol && !inrow) continue;
      const long q = o + (long)dy * PW + dx;
      const float8 qr = LD8(vr + q), qg = LD8(vg + q), qb = LD8(vb + q);
      const int8 usable = qr >= 0.0f;
      const int8 lit = usable & ((qr > 0.0f) | (qg > 0.0f) | (qb > 0.0f));
      const int8 unlit = usable & ~lit;
      const float8 l = lum8(qr, qg, qb);
      if (incol) {
        const int c = dx + EDGE_REACH;
        con[c] &= lit, coff[c] &= unlit;
        cmin[c] = dy == -EMIT_EDGE ? l : fmin(cmin[c], l);
        cmax[c] = dy == -EMIT_EDGE ? l : fmax(cmax[c], l);
        if (dx == 0) cuse &= usable;
      }
      if (inrow) {
        const int r = dy + EDGE_REACH;
        ron[r] &= lit, roff[r] &= unlit;
        rmin[r] = dx == -EMIT_EDGE ? l : fmin(rmin[r], l);
        rmax[r] = dx == -EMIT_EDGE ? l : fmax(rmax[r], l);
        if (dy == 0) ruse &= usable;
      }
    }
  int8 clo_on = (int8)(0), clo_off = (int8)(0), chi_on = (int8)(0), chi_off = (int8)(0);
  int8 rlo_on = (int8)(0), rlo_off = (int8)(0), rhi_on = (int8)(0), rhi_off = (int8)(0);
  float8 clevel = (float8)(0.0f), rlevel = (float8)(0.0f);  // the lit runs' largest luminance
#pragma unroll
  for (int d = 1; d <= EDGE_REACH; ++d) {
    // A lit run counts where it is even: its largest luminance within EDGE_EVEN of its smallest.
    const int lc = EDGE_REACH - d, hc = EDGE_REACH + d;
    const int8 cl = con[lc] & (cmax[lc] <= EDGE_EVEN * cmin[lc]);
    const int8 ch = con[hc] & (cmax[hc] <= EDGE_EVEN * cmin[hc]);
    const int8 rl = ron[lc] & (rmax[lc] <= EDGE_EVEN * rmin[lc]);
    const int8 rh = ron[hc] & (rmax[hc] <= EDGE_EVEN * rmin[hc]);
    clo_on |= cl, clo_off |= coff[lc], chi_on |= ch, chi_off |= coff[hc];
    rlo_on |= rl, rlo_off |= roff[lc], rhi_on |= rh, rhi_off |= roff[hc];
    clevel = fmax(clevel, select(clevel, cmax[lc], cl));
    clevel = fmax(clevel, select(clevel, cmax[hc], ch));
    rlevel = fmax(rlevel, select(rlevel, rmax[lc], rl));
    rlevel = fmax(rlevel, select(rlevel, rmax[hc], rh));
  }
  int8 cspread = (int8)(-1), rspread = (int8)(-1);
  if (P[P_SAMPLES] >= (float)EDGE_SPREAD_SAMPLES) {
    // the pixel's own run one share of the light (prepare.hpp straightEdge)
    float8 cm = (float8)(0.0f), rm = (float8)(0.0f), css = (float8)(0.0f), rss = (float8)(0.0f);
    for (int i = -EMIT_EDGE; i <= EMIT_EDGE; ++i) {
      const long qc = o + (long)i * PW, qr = o + i;
      cm += lum8(LD8(vr + qc), LD8(vg + qc), LD8(vb + qc));
      rm += lum8(LD8(vr + qr), LD8(vg + qr), LD8(vb + qr));
    }
    cm /= (float)(2 * EMIT_EDGE + 1), rm /= (float)(2 * EMIT_EDGE + 1);
    for (int i = -EMIT_EDGE; i <= EMIT_EDGE; ++i) {
      const long qc = o + (long)i * PW, qr = o + i;
      const float8 ec = lum8(LD8(vr + qc), LD8(vg + qc), LD8(vb + qc)) - cm;
      const float8 er = lum8(LD8(vr + qr), LD8(vg + qr), LD8(vb + qr)) - rm;
      css += ec * ec, rss += er * er;
    }
    const float k = EDGE_SPREAD * (float)(2 * EMIT_EDGE);
    cspread = !(css * P[P_SAMPLES] > k * fmax(cm * (clevel - cm), 0.0f));
    rspread = !(rss * P[P_SAMPLES] > k * fmax(rm * (rlevel - rm), 0.0f));
  }
  *col = cuse & ~con[EDGE_REACH] & ~coff[EDGE_REACH] & ((clo_off & chi_on) | (clo_on & chi_off)) &
         cspread;
  *row = ~*col & ruse & ~ron[EDGE_REACH] & ~roff[EDGE_REACH] &
         ((rlo_off & rhi_on) | (rlo_on & rhi_off)) & rspread;
}
#endif

#if PIXEL_FILTER
// pixel_filter() of stages.cl on 8 pixels, in its order of operations: the 3x3 Gaussian of a
// colour plane over the taps that pass the geometric test (pm), or of the emission (alone)
// over every tap. Taps outside the image hold the unusable sentinel and weigh nothing.
inline void pixel_filter8(__global const float* vr, __global const float* vg,
                          __global const float* vb, long o, int PW, const int8* pm, int alone,
                          __constant float* P, __global float4* out, int p, int count) {
  const float w1 = alone ? P[P_EMIT_W1] : P[P_PIXEL_W1], w2 = alone ? P[P_EMIT_W2] : P[P_PIXEL_W2];
  const float l1 = alone ? P[P_LIGHT_W1] : w1, l2 = alone ? P[P_LIGHT_W2] : w2;
  const float8 zero = 0.0f;
  // The emission where the pixel's own sample is lit: the lit weights (Params::emissionSigmaLight).
  const int8 lit =
      alone ? (LD8(vr + o) > 0.0f) | (LD8(vg + o) > 0.0f) | (LD8(vb + o) > 0.0f) : (int8)(0);
  float8 ar = zero, ag = zero, ab = zero, wsum = zero;
#pragma unroll
  for (int t = 0; t < 9; ++t) {
    const int dx = t % 3 - 1, dy = t / 3 - 1;
    const long q = o + (long)dy * PW + dx;
    const float8 qr = LD8(vr + q), qg = LD8(vg + q), qb = LD8(vb + q);
    const float tw = t == 4 ? 1.0f : (dx != 0 && dy != 0 ? w2 : w1);
    const float tl = t == 4 ? 1.0f : (dx != 0 && dy != 0 ? l2 : l1);
    int8 m = qr >= 0.0f;
    if (!alone && t != 4) m &= pm[t];
    const float8 w = select(zero, select((float8)(tw), (float8)(tl), lit), m);
    ar += w * qr, ag += w * qg, ab += w * qb;
    wsum += w;
  }
  const int8 some = wsum > 0.0f;
  float8 rr = select(zero, ar / wsum, some), rg = select(zero, ag / wsum, some),
         rb = select(zero, ab / wsum, some), rw = select(zero, (float8)(1.0f), some);
#if EMIT_EDGE > 0
  if (alone) {  // at a light's straight edge the mean of the pixel's run (straight_edge8)
    int8 col, row;
    straight_edge8(vr, vg, vb, o, PW, P, &col, &row);
    if (ANY8(col | row)) {
      float8 cr = zero, cg = zero, cb = zero, sr = zero, sg = zero, sb = zero;
      for (int i = -EMIT_EDGE; i <= EMIT_EDGE; ++i) {
        cr += LD8(vr + o + (long)i * PW), cg += LD8(vg + o + (long)i * PW);
        cb += LD8(vb + o + (long)i * PW);
        sr += LD8(vr + o + i), sg += LD8(vg + o + i), sb += LD8(vb + o + i);
      }
      const float len = (float)(2 * EMIT_EDGE + 1);
      rr = select(select(rr, sr / len, row), cr / len, col);
      rg = select(select(rg, sg / len, row), cg / len, col);
      rb = select(select(rb, sb / len, row), cb / len, col);
      rw = select(rw, (float8)(1.0f), col | row);
    }
  }
#endif
  store_lanes(out, p, count, rr, rg, rb, rw);
}
#endif

#if COVER_PLANE >= 0
// cover_edge of common.cl on 8 pixels of the kinds K (the margin's -1 outside the image).
inline int8 cover_edge8(__global const float* K, long o, int PW) {
  const float8 kp = LD8(K + o);
  const float8 kl = LD8(K + o - 1), kr = LD8(K + o + 1), ku = LD8(K + o - PW), kd = LD8(K + o + PW);
  const int8 row = (fabs(kl - kp) <= COVER_TOL) & (fabs(kr - kp) <= COVER_TOL);
  const int8 col = (fabs(ku - kp) <= COVER_TOL) & (fabs(kd - kp) <= COVER_TOL);
  return (kp > 1.0f) & (kp < 1.5f) & (row | col);
}
// The lanes of cov whose pixel (kind kp, limit lim = COVER_RATIO lp + COVER_FLOOR) refuses the
// sample (r, g, b) of kind kq (cover_refuses).
inline int8 cover_refuses8(int8 cov, float8 kp, float8 kq, float8 lim, float8 r, float8 g,
                           float8 b) {
  return cov & (kq > kp) & (lum8(r, g, b) > lim);
}
// dark_line of common.cl on 8 pixels of the plane (r, g, b) and the kinds K (the margin's -1
// outside the image, as an unusable sample's): lp their luminances, lim their limits.
inline float8 line_lum8(__global const float* r, __global const float* g, __global const float* b,
                        long q) {
  const float8 qr = LD8(r + q);
  return select(lum8(qr, LD8(g + q), LD8(b + q)), (float8)(-1.0f), qr < 0.0f);
}
inline int8 dark_line8(__global const float* K, __global const float* r, __global const float* g,
                       __global const float* b, long o, int PW, float8 lp, float8 lim) {
  const float8 dark = LINE_DARK * lp + COVER_FLOOR;
#define DARK(q) ((line_lum8(r, g, b, q) >= 0.0f) & (line_lum8(r, g, b, q) <= dark))
#define BRIGHT(q) ((line_lum8(r, g, b, q) > lim) & (LD8(K + (q)) > LINE_KIND))
  int8 col = (int8)(-1), row = (int8)(-1);
  for (int i = 1; i <= DARK_RUN; ++i) {
    col &= DARK(o - i * PW) & DARK(o + i * PW);
    row &= DARK(o - i) & DARK(o + i);
  }
  col &= (BRIGHT(o - 1) & BRIGHT(o - 2)) | (BRIGHT(o + 1) & BRIGHT(o + 2));
  row &= (BRIGHT(o - PW) & BRIGHT(o - 2 * PW)) | (BRIGHT(o + PW) & BRIGHT(o + 2 * PW));
#undef DARK
#undef BRIGHT
  return (LD8(r + o) >= 0.0f) & (col | row);
}
// The covered-share test's per-pixel state for plane c: cov the lanes at an edge and line
// those on a dark line (none but on COVER_PLANE), covers whether any lane is either, ckp
// their kinds, clim their limits.
#define COVER_SETUP(c)                                                                     \
  const int8 cov = (c) == COVER_PLANE ? cover_edge8(ARR(G, 0), o, PW) : (int8)(0);         \
  const float8 ckp = LD8(ARR(G, 0) + o);                                                   \
  const float8 clim = COVER_RATIO * lum8(br, bg, bb) + COVER_FLOOR;                        \
  const int8 line = (c) == COVER_PLANE && DARK_RUN > 0                                     \
                        ? dark_line8(ARR(G, 0), vr, vg, vb, o, PW, lum8(br, bg, bb), clim) \
                        : (int8)(0);                                                       \
  const int covers = ANY8(cov | line);
// The lanes that refuse the sample (r, g, b) of kind kq: cover_refuses, or on a dark line
// and the sample above the limit.
#define COVER_REFUSES(kq, r, g, b) \
  (cover_refuses8(cov, ckp, kq, clim, r, g, b) | (line & (lum8(r, g, b) > clim)))
#endif

// One descriptor for every plane, binary weights: the photometric tests run with the
// geometric ones, once per tap (below).
#define FUSED (SHARED_DESC && !SIM_GEOMETRY && !WEIGHTS_SMOOTH)

// common.cl escaped_bound for 8 pixels of kinds kp.
inline float8 escaped_bound8(float8 bound, float8 lo, float8 hi, float8 kp, __constant float* P) {
  if (P[P_K_OUT_ESC] < 0.0f) return bound;
  return select(bound, fmin(bound, hi + P[P_K_OUT_ESC] * (hi - lo)), kp == KIND_ESCAPED);
}

// The geometric test of the 8 lanes against tap (dx, dy) at q (docs/algorithm.md, similarity
// steps 2 to 4): kinds kp (kb kind_takes' base; hit: not background), normals n, vertices v,
// the vertex bound squared bnd2.
inline int8 geometry8(__global const float* G, ulong PN, long q, int dx, int dy, float8 kp,
                      float8 kb, int8 hit, float8 nx, float8 ny, float8 nz, float8 vx, float8 vy,
                      float8 vz, float8 bnd2, float tau_n2, float8 pb2) {
  const float8 kq = LD8(ARR(G, 0) + q);
  int8 m = (fabs(kq - kp) <= TAU_K) | (kq == kb);
  int8 g = (int8)(-1);
#if HAS_NORMAL
  const float8 dn =
      fma(nz, LD8(ARR(G, 3) + q), fma(ny, LD8(ARR(G, 2) + q), nx * LD8(ARR(G, 1) + q)));
  g &= 1.0f - dn <= tau_n2;  // sqrt(max(0, .)) <= tau_n, without the sqrt
#endif
#if HAS_VERTEX
  const float8 ex = LD8(ARR(G, 4) + q) - vx, ey = LD8(ARR(G, 5) + q) - vy,
               ez = LD8(ARR(G, 6) + q) - vz;
  const float fx = (float)dx, fy = (float)dy, s = 1.0f + sqrt(fx * fx + fy * fy);
  g &= fma(ez, ez, fma(ey, ey, ex * ex)) <= bnd2 * (s * s);
#if HAS_PLANE
  const float8 dpl = fma(nz, ez, fma(ny, ey, nx * ex));
  g &= dpl * dpl <= pb2;
#endif
#endif
  return m & (g | ~hit);
}

#if HAS_PLANE
// common.cl plane_offset on 8 lanes: q's distance from the lanes' tangent planes, 0 outside
// the image (the padding's kind, -1).
inline float8 plane_offset8(__global const float* G, ulong PN, long q, float8 kp, float8 nx,
                            float8 ny, float8 nz, float8 vx, float8 vy, float8 vz) {
  const float8 kq = LD8(ARR(G, 0) + q);
  const float8 d = fabs(fma(nz, LD8(ARR(G, 6) + q) - vz,
                            fma(ny, LD8(ARR(G, 5) + q) - vy, nx * (LD8(ARR(G, 4) + q) - vx))));
  const float8 far = select((float8)(INFINITY), d, (fabs(kq - kp) <= TAU_K) & (kq > 0.0f));
  return select(far, (float8)(0.0f), kq < 0.0f);
}
#endif
// common.cl plane_bound2 on the 8 lanes at o (outside the image the padded kind is -1);
// INFINITY without the plane test.
inline float8 plane_bound8(__global const float* G, ulong PN, long o, int PW, float8 kp, float8 nx,
                           float8 ny, float8 nz, float8 vx, float8 vy, float8 vz,
                           __constant float* P) {
#if HAS_PLANE
  float8 r = (float8)(INFINITY);
  const int lx[4] = {1, 0, 1, 1}, ly[4] = {0, 1, 1, -1};
  for (int i = 0; i < 4; ++i) {
    const long d = (long)ly[i] * PW + lx[i];
    r = fmin(r, fmax(plane_offset8(G, PN, o - d, kp, nx, ny, nz, vx, vy, vz),
                     plane_offset8(G, PN, o + d, kp, nx, ny, nz, vx, vy, vz)));
  }
  const float8 b = fma((float8)(PLANE_RESIDUAL), r, P[P_TAU_P] * LD8(ARR(G, 7) + o));
  return b * b;
#else
  return (float8)(INFINITY);
#endif
}

#if ORIENT_PLANE >= 0
// common.cl orient_result on 8 lanes, in its order of operations.
inline void orient_result8(float8 br, float8 bg, float8 bb, float8 ar, float8 ag, float8 ab,
                           float8 ws, int8 usable, float8 oar, float8 oag, float8 oab, float8 ows,
                           float8 ow2, float8 ol, float8 ol2, float8 ot, float starved, float8* mr,
                           float8* mg, float8* mb, float8* t) {
  const float8 zero = 0.0f;
  const float8 wo = ows + select(zero, (float8)(1.0f), usable);
  const int8 has = wo > 0.0f;
  *mr = select(br, br + oar / wo, has), *mg = select(bg, bg + oag / wo, has);
  *mb = select(bb, bb + oab / wo, has);
  const int8 some = ws > 0.0f;
  const float8 lb = select(zero, lum8(br + ar / ws, bg + ag / ws, bb + ab / ws), some);
  const float8 os = fmax(ows, 1e-30f);
  const float8 mean = ol / os, var = fmax(ol2 / os - mean * mean, 0.0f);
  const float8 neff = fmax(ows * ows / fmax(ow2, 1e-30f), 1.0f);
  const float8 se = sqrt(var / neff) + ORIENT_SE_FLOOR * fabs(lb) + 1e-6f;
  const float8 z = fabs(lum8(*mr, *mg, *mb) - lb) / se;
  const float8 tw = clamp(ows / ORIENT_MIN_WEIGHT - 1.0f, 0.0f, 1.0f);
  const float8 tz = clamp((z - ORIENT_Z0) / (ORIENT_Z1 - ORIENT_Z0), 0.0f, 1.0f);
  *t = select(zero, ot * tw * tz, (ws >= starved) & (ows >= ORIENT_MIN_WEIGHT));
}
#endif

// The filter of 8 pixels (docs/algorithm.md, Similarity), as filter() in filter.cl: per
// plane, the average of the usable samples of the window that pass the tests,
// base + sum(w (v - base)) / sum(w), summed in the reference's order.
__kernel void filter8(__global const float* G, __global const float* V, __global const float* D,
                      __global float4* out, __global uint* T, int W, int H, int M, int PW, ulong PN,
                      __constant float* P
#if ORIENT_PLANE >= 0
                      ,
                      __global const float4* O, __global float4* A
#endif
) {
  const int x0 = get_global_id(0) * 8, y = get_global_id(1);
  if (x0 >= W || y >= H) return;
  const long o = (long)(y + M) * PW + x0 + M;
  const int npix = W * H, p = y * W + x0, count = min(8, W - x0);
  const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7) + x0;
  const float tau_d2 = P[P_TAU_D] * P[P_TAU_D];
  const float tau_n2 = P[P_TAU_N] * P[P_TAU_N], tau_x = P[P_TAU_X];
  const float8 kp = LD8(ARR(G, 0) + o);  // the lanes' own kinds

  // Geometry, once for every plane: gm[t] is the lane mask of tap t, gany[t] whether any
  // lane passes.
  int gany[NTAPS];
#if !FUSED
  int8 gm[NTAPS];
#else
  // One descriptor for every plane: its interval, distance and outlier tests join the
  // geometry's, once per tap; gw[t] is then the weight of tap t's value (the outlier clamp's
  // factor, 1 without one) where the tap passes, -1 where it does not.
  float8 gw[NTAPS];
  const float8 lop = LD8(D + o), hip = LD8(D + PN + o);
  float8 dp[7];
  for (int j = 0; j < 7; ++j) dp[j] = LD8(D + (ulong)(3 + j) * PN + o);
  const int8 act = lop <= hip;
#if OUTLIERS
  const float8 bound = escaped_bound8(LD8(D + 10 * PN + o), lop, hip, kp, P);
  const float8 nbound = escaped_bound8(LD8(D + 11 * PN + o), lop, hip, kp, P);
#endif
#endif
#if MASK_IN
  // The second pass: the same geometric tests as the first pass's over these taps, read
  // back from the bits the first pass left in T (tap t is bit t, the pixel's own clear).
  {
    const uint8 lo = vload8(0, T + o), hi = vload8(0, T + PN + o);
    for (int t = 0; t < NTAPS; ++t) {
      const uint8 bit = (t < 32 ? lo >> (uint)t : hi >> (uint)(t - 32)) & 1u;
      const int8 m = t == NTAPS / 2 ? (int8)(0) : -as_int8(bit);
      gm[t] = m;
      gany[t] = ANY8(m);
    }
  }
#else
  {
#if MASK_OUT && FUSED
    // For the second pass: the geometric test of the taps within MASK_OUT, one bit each.
    uint8 tlo = 0, thi = 0;
#endif
    const float8 nx = LD8(ARR(G, 1) + o), ny = LD8(ARR(G, 2) + o), nz = LD8(ARR(G, 3) + o);
    const float8 vx = LD8(ARR(G, 4) + o), vy = LD8(ARR(G, 5) + o), vz = LD8(ARR(G, 6) + o);
    const float8 bnd = tau_x * LD8(ARR(G, 7) + o), bnd2 = bnd * bnd;
    const float8 pb2 = plane_bound8(G, PN, o, PW, kp, nx, ny, nz, vx, vy, vz, P);
    const int8 hit = kp != 0.0f;
    const float8 kb = kind_base8(kp);  // kind_takes' base
    int t = 0;
    for (int dy = -RADIUS; dy <= RADIUS; ++dy) {
#pragma clang loop vectorize(disable)
      for (int dx = -RADIUS; dx <= RADIUS; ++dx, ++t) {
        const long q = o + (long)dy * PW + dx;
        int8 m =
            geometry8(G, PN, q, dx, dy, kp, kb, hit, nx, ny, nz, vx, vy, vz, bnd2, tau_n2, pb2);
#if MASK_OUT && FUSED
        if (abs(dx) <= MASK_OUT && abs(dy) <= MASK_OUT)
          tap_bit(&tlo, &thi, (dy + MASK_OUT) * (2 * MASK_OUT + 1) + dx + MASK_OUT, m);
#endif
        if (dx == 0 && dy == 0) m = (int8)(0);
#if FUSED
        float8 w = -1.0f;
        m &= act;
        if (ANY8(m)) {
          m &= ~(lop > LD8(D + PN + q)) & ~(LD8(D + q) > hip);
          float8 dd = dp[0] - LD8(D + 3 * PN + q);
          float8 d2 = dd * dd;
#pragma unroll
          for (int j = 1; j < 7; ++j) {
            dd = dp[j] - LD8(D + (ulong)(3 + j) * PN + q);
            d2 = mad(dd, dd, d2);
          }
          m &= ~(d2 > tau_d2);
          float8 f = 1.0f;
#if OUTLIERS
          const float8 lq = LD8(D + 2 * PN + q);
          const float8 b = NEAR_TAP(dx, dy) ? nbound : bound;
          const int8 over = m & (lq > b);
#if OUTLIERS == 1
          m &= ~over;
#else
          if (ANY8(over)) f = select(f, b / lq, over);  // rare: fireflies
#endif
#endif
          w = select(w, f, m);
        }
        gw[t] = w;
#else
        gm[t] = m;
#endif
        gany[t] = ANY8(m);
      }
    }
#if MASK_OUT
#if !FUSED
    // For the second pass: the geometric test of the taps within MASK_OUT, one bit each
    // (the pixel's own clear).
    uint8 tlo = 0, thi = 0;
    for (int dy = -MASK_OUT; dy <= MASK_OUT; ++dy)
      for (int dx = -MASK_OUT; dx <= MASK_OUT; ++dx)
        tap_bit(&tlo, &thi, (dy + MASK_OUT) * (2 * MASK_OUT + 1) + dx + MASK_OUT,
                gm[(dy + RADIUS) * (2 * RADIUS + 1) + dx + RADIUS]);
#endif
    vstore8(tlo, 0, T + o);
    vstore8(thi, 0, T + PN + o);
#endif
  }
#endif

  for (int c = 0; c < NPLANES; ++c) {
#if KEEP_INACTIVE
    if (!plane_active[c]) continue;  // the first pass's result stays in out
#endif
    __global const float* vr = ARR(V, 3 * c);
    __global const float* vg = ARR(V, 3 * c + 1);
    __global const float* vb = ARR(V, 3 * c + 2);
    const float8 pr = LD8(vr + o);
    const int8 usable = pr >= 0.0f;
    const float8 zero = 0.0f;
#if PIXEL_FILTER
    if (plane_is_colour[c] || plane_level[c] == 3) continue;  // pixel8's
#endif
    const float8 br = select(zero, pr, usable), bg = select(zero, LD8(vg + o), usable),
                 bb = select(zero, LD8(vb + o), usable);
    float8 wsum = select(zero, (float8)(1.0f), usable);
    float8 ar = 0.0f, ag = 0.0f, ab = 0.0f;
    const int active = plane_active[c];
#if FUSED
    // Per plane only the sample's own usability and the weighted sums remain.
    if (active && !zero_window(vr, vg, vb, o, PW, usable, lane, W)) {
#if COVER_PLANE >= 0
      COVER_SETUP(c)
#endif
      for (int t = 0; t < NTAPS; ++t) {
        if (!gany[t]) continue;
        const long q =
            o + (long)(t / (2 * RADIUS + 1) - RADIUS) * PW + t % (2 * RADIUS + 1) - RADIUS;
        const float8 qr = LD8(vr + q), qg = LD8(vg + q), qb = LD8(vb + q);
        int8 m = (gw[t] >= 0.0f) & (qr >= 0.0f);
#if COVER_PLANE >= 0
        if (covers) m &= ~COVER_REFUSES(LD8(ARR(G, 0) + q), qr, qg, qb);
#endif
        // As the reference: the value scaled by the clamp's factor, less the pixel's own.
        ar += select(zero, gw[t] * qr - br, m);
        ag += select(zero, gw[t] * qg - bg, m);
        ab += select(zero, gw[t] * qb - bb, m);
        wsum += select(zero, (float8)(1.0f), m);
      }
    }
    const int8 some = wsum > 0.0f;
    store_lanes(out + c * npix, p, count, select(zero, br + ar / wsum, some),
                select(zero, bg + ag / wsum, some), select(zero, bb + ab / wsum, some),
                select(zero, wsum, some));
  }
}
#else
#if ORIENT_PLANE >= 0
    // The oriented estimate of ORIENT_PLANE (docs/algorithm.md, Oriented estimate): sums over
    // the same accepted samples, each weighted by a Gaussian along the structure (onx, ony:
    // the direction across it, ot its weight from the host); ow2, ol and ol2 for its noise.
    float8 oar = 0.0f, oag = 0.0f, oab = 0.0f, ows = 0.0f, ow2 = 0.0f, ol = 0.0f, ol2 = 0.0f;
    float8 onx = 0.0f, ony = 0.0f, ot = 0.0f, ounused;
    int orient = 0;
    if (c == ORIENT_PLANE) {
      px8(O + p, 0, count == 8, lane < W, &onx, &ony, &ot, &ounused);
      orient = ANY8(ot > 0.0f);
    }
#endif
    if (active) {
#if !SIM_GEOMETRY
      __global const float* dk = ARR(D, DESC_SLOTS * desc_slot[c]);
      const float8 lop = LD8(dk + o), hip = LD8(dk + PN + o);
      float8 dp[7];
      for (int j = 0; j < 7; ++j) dp[j] = LD8(dk + (ulong)(3 + j) * PN + o);
      const int8 act = lop <= hip;
#if OUTLIERS
      const float8 bound = escaped_bound8(LD8(dk + 10 * PN + o), lop, hip, kp, P);
      const float8 nbound = escaped_bound8(LD8(dk + 11 * PN + o), lop, hip, kp, P);
#endif
#else
      const int8 act = (int8)(-1);
#endif
      // A window whose samples are all zero (a light that does not reach here) averages to
      // zero. Skip it when every lane's own sample is usable: its weight sum is then at
      // least 1 and the result is exactly that of the loop below.
      const int skip = zero_window(vr, vg, vb, o, PW, usable, lane, W);
      if (ANY8(act) && !skip) {
#if COVER_PLANE >= 0
        COVER_SETUP(c)
#endif
        int t = 0;
        for (int dy = -RADIUS; dy <= RADIUS; ++dy) {
          // A row within the near bound's reach runs in three segments, the middle one with
          // the near bound (NEAR_TAP): the taps' loop itself stays as without it (a select
          // per tap cost the filter 5 to 10%).
          const int nr = OUTLIER_NEAR && abs(dy) <= NEAR_REACH;
          for (int seg = 0; seg < (nr ? 3 : 1); ++seg) {
            const int xa = !nr || seg == 0 ? -RADIUS
                           : seg == 1      ? max(-NEAR_REACH, -RADIUS)
                                           : NEAR_REACH + 1;
            const int xb = !nr || seg == 2 ? RADIUS
                           : seg == 0      ? -NEAR_REACH - 1
                                           : min(NEAR_REACH, RADIUS);
#if !SIM_GEOMETRY && OUTLIERS
            const float8 bs = nr && seg == 1 ? nbound : bound;
#endif
            for (int dx = xa; dx <= xb; ++dx, ++t) {
              if (!gany[t]) continue;
              const long q = o + (long)dy * PW + dx;
              int8 m = gm[t] & act;
              float8 qr = LD8(vr + q);
              m &= qr >= 0.0f;
#if !SIM_GEOMETRY
              m &= (lop <= LD8(dk + PN + q)) & (LD8(dk + q) <= hip);
              float8 dd = dp[0] - LD8(dk + 3 * PN + q);
              float8 d2 = dd * dd;
#pragma unroll
              for (int j = 1; j < 7; ++j) {
                dd = dp[j] - LD8(dk + (ulong)(3 + j) * PN + q);
                d2 = mad(dd, dd, d2);
              }
#if WEIGHTS_SMOOTH
              const float8 wt = exp(-d2 / tau_d2);
#else
              m &= ~(d2 > tau_d2);
              if (!ANY8(m)) continue;
#endif
#endif
              float8 qg = LD8(vg + q), qb = LD8(vb + q);
#if COVER_PLANE >= 0
              // The sample as it comes, before the outlier clamp (as the reference).
              if (covers) m &= ~COVER_REFUSES(LD8(ARR(G, 0) + q), qr, qg, qb);
#endif
#if !SIM_GEOMETRY && OUTLIERS
              const float8 lq = SHARED_DESC ? LD8(dk + 2 * PN + q) : lum8(qr, qg, qb);
              const int8 over = m & (lq > bs);
              if (ANY8(over)) {
#if OUTLIERS == 1
                m &= ~over;
#else
                const float8 f = select((float8)(1.0f), bs / lq, over);
                qr *= f, qg *= f, qb *= f;
#endif
              }
#endif
#if !SIM_GEOMETRY && WEIGHTS_SMOOTH
              ar += select(zero, wt * (qr - br), m);
              ag += select(zero, wt * (qg - bg), m);
              ab += select(zero, wt * (qb - bb), m);
              wsum += select(zero, wt, m);
#else
              ar += select(zero, qr - br, m);
              ag += select(zero, qg - bg, m);
              ab += select(zero, qb - bb, m);
              wsum += select(zero, (float8)(1.0f), m);
#endif
            }
          }
        }
#if ORIENT_PLANE >= 0
#if COVER_PLANE == ORIENT_PLANE
#error "the oriented plane has no covered-share test"
#endif
        // The oriented sums, in a loop of their own (the loop above stays as it is where no
        // lane has a weight): the same tests and clamp, and the same order of the taps.
        t = 0;
        for (int dy = -RADIUS; orient && dy <= RADIUS; ++dy) {
          for (int dx = -RADIUS; dx <= RADIUS; ++dx, ++t) {
            if (!gany[t]) continue;
            const float8 ua = (float)dx * onx + (float)dy * ony;
            const float8 ub = (float)dy * onx - (float)dx * ony;
            const float8 arg = ua * ua * P[P_ORIENT_AN] + ub * ub * P[P_ORIENT_AT];
            int8 m = gm[t] & act & (arg < ORIENT_CUT);  // beyond it the weight is negligible
            if (!ANY8(m)) continue;
            const long q = o + (long)dy * PW + dx;
            float8 qr = LD8(vr + q);
            m &= qr >= 0.0f;
            m &= (lop <= LD8(dk + PN + q)) & (LD8(dk + q) <= hip);
            float8 dd = dp[0] - LD8(dk + 3 * PN + q);
            float8 d2 = dd * dd;
#pragma unroll
            for (int j = 1; j < 7; ++j) {
              dd = dp[j] - LD8(dk + (ulong)(3 + j) * PN + q);
              d2 = mad(dd, dd, d2);
            }
#if WEIGHTS_SMOOTH
            const float8 wt = exp(-d2 / tau_d2);
#else
            m &= ~(d2 > tau_d2);
            if (!ANY8(m)) continue;
#endif
            float8 qg = LD8(vg + q), qb = LD8(vb + q);
#if OUTLIERS
            const float8 lq0 = lum8(qr, qg, qb);
            const float8 b = NEAR_TAP(dx, dy) ? nbound : bound;
            const int8 over = m & (lq0 > b);
            if (ANY8(over)) {
#if OUTLIERS == 1
              m &= ~over;
#else
              const float8 f = select((float8)(1.0f), b / lq0, over);
              qr *= f, qg *= f, qb *= f;
#endif
            }
#endif
            float8 ow = exp(-arg);
#if WEIGHTS_SMOOTH
            ow *= wt;
#endif
            ow = select(zero, ow, m);
            const float8 lq = lum8(qr, qg, qb);
            oar += ow * (qr - br), oag += ow * (qg - bg), oab += ow * (qb - bb);
            ows += ow, ow2 += ow * ow, ol += ow * lq, ol2 += ow * (lq * lq);
          }
        }
#endif
      }
    }
#if ORIENT_PLANE >= 0
    if (c == ORIENT_PLANE) {
      // common.cl orient_result, lane by lane.
      float8 mr, mg, mb, t;
      orient_result8(br, bg, bb, ar, ag, ab, wsum, usable, oar, oag, oab, ows, ow2, ol, ol2, ot,
                     P[P_STARVED], &mr, &mg, &mb, &t);
      store_lanes(A, p, count, mr, mg, mb, orient ? t : zero);
    }
#endif
    const float8 rr = br + ar / wsum, rg = bg + ag / wsum, rb = bb + ab / wsum;
    const int8 some = wsum > 0.0f;
    store_lanes(out + c * npix, p, count, select(zero, rr, some), select(zero, rg, some),
                select(zero, rb, some), select(zero, wsum, some));  // w: the weight accepted
  }
}
#endif

// The lanes' left (x - 1) and right (x + 1) neighbours of the 8 values v, with l and r the
// values before and after them.
inline float8 from_left8(float8 v, float l) { return (float8)(l, v.s012, v.s3456); }
inline float8 from_right8(float8 v, float r) { return (float8)(v.s1234, v.s567, r); }

// One tap of edge_blend8: stages.cl edge_tap on 8 lanes of weight wt (0 where the tap is
// outside the image).
inline void edge_tap8(float8 vr, float8 vg, float8 vb, float8 vw, float8 wt, float8 pr, float8 pg,
                      float8 pb, float8* ar, float8* ag, float8* ab, float8* wsum) {
  const float8 zero = 0.0f, w = select(zero, wt, vw != 0.0f);
  const int8 on = w != 0.0f;
  *ar += w * select(zero, vr - pr, on);
  *ag += w * select(zero, vg - pg, on);
  *ab += w * select(zero, vb - pb, on);
  *wsum += w;
}

// The three taps of one row of the 3x3 (weights wl, wc, wr from the left) on 8 pixels from x0.
inline void edge_row8(__global const float4* row, int x0, int width, float8 wl, float8 wc,
                      float8 wr, float8 pr, float8 pg, float8 pb, float8* ar, float8* ag,
                      float8* ab, float8* wsum) {
  float8 vr, vg, vb, vw;
  load_px8(row + x0, &vr, &vg, &vb, &vw);
  // The pixels beside the 8, clamped into the row (a tap outside it weighs 0).
  const float4 l = row[max(x0 - 1, 0)], r = row[min(x0 + 8, width - 1)];
  edge_tap8(from_left8(vr, l.x), from_left8(vg, l.y), from_left8(vb, l.z), from_left8(vw, l.w), wl,
            pr, pg, pb, ar, ag, ab, wsum);
  edge_tap8(vr, vg, vb, vw, wc, pr, pg, pb, ar, ag, ab, wsum);
  edge_tap8(from_right8(vr, r.x), from_right8(vg, r.y), from_right8(vb, r.z), from_right8(vw, r.w),
            wr, pr, pg, pb, ar, ag, ab, wsum);
}

// stages.cl edge_blend on 8 pixels of a row per work-item (the 3x3 in the same order of
// operations, each row of it loaded once for the 8), one plane per work-item along z.
__kernel void edge_blend8(__global const float4* in, __global float4* out, int width, int height,
                          __constant float* P) {
  const int x0 = get_global_id(0) * 8, y = get_global_id(1), c = get_global_id(2);
  if (x0 >= width || y >= height) return;
  const int npix = width * height, count = min(8, width - x0);
  __global const float4* row = in + c * npix + y * width;
  float8 pr, pg, pb, pw;
  load_px8(row + x0, &pr, &pg, &pb, &pw);
  if (!plane_edge[c]) {  // the same for the whole work-group
    store_lanes(out + c * npix, y * width + x0, count, pr, pg, pb, pw);
    return;
  }
  const int ind = plane_edge[c] == 2;
  const float8 zero = 0.0f, w1 = P[ind ? P_EDGEI_W1 : P_EDGE_W1],
               w2 = P[ind ? P_EDGEI_W2 : P_EDGE_W2];
  const int up = y > 0, down = y + 1 < height;
  const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7) + x0;
  const int8 left = lane > 0, right = lane + 1 < width;
  const float8 l1 = select(zero, w1, left), l2 = select(zero, w2, left);
  const float8 r1 = select(zero, w1, right), r2 = select(zero, w2, right);
  float8 ar = zero, ag = zero, ab = zero, wsum = zero;
  // In the reference's order: the rows from the top, each from the left.
  if (up)
    edge_row8(row - width, x0, width, l2, w1, r2, pr, pg, pb, &ar, &ag, &ab, &wsum);
  else  // the row itself at weight 0, as edge_blend reads it
    edge_row8(row, x0, width, zero, zero, zero, pr, pg, pb, &ar, &ag, &ab, &wsum);
  edge_row8(row, x0, width, l1, (float8)(1.0f), r1, pr, pg, pb, &ar, &ag, &ab, &wsum);
  if (down)
    edge_row8(row + width, x0, width, l2, w1, r2, pr, pg, pb, &ar, &ag, &ab, &wsum);
  else
    edge_row8(row, x0, width, zero, zero, zero, pr, pg, pb, &ar, &ag, &ab, &wsum);
  // An unusable pixel keeps its value (its own weight is 0, and nothing is added to it).
  const int8 usable = pw != 0.0f;
  store_lanes(out + c * npix, y * width + x0, count, select(pr, pr + ar / wsum, usable),
              select(pg, pg + ag / wsum, usable), select(pb, pb + ab / wsum, usable), pw);
}

#if PIXEL_FILTER
// The colour planes' and the emission's pixel filter (pixel_filter8) on 8 pixels, after
// filter8, which leaves those planes alone: the 3x3's geometric tests as filter8's. Where
// filter8 has left its taps' bits for the second pass (MASK_OUT, 1 to 3), the 3x3's are read
// from them, not tested again (pixel_filter8 reads no test of the pixel itself).
__kernel void pixel8(__global const float* G, __global const float* V, __global float4* out,
                     __global const uint* T, int W, int H, int M, int PW, ulong PN,
                     __constant float* P) {
  const int x0 = get_global_id(0) * 8, y = get_global_id(1);
  if (x0 >= W || y >= H) return;
  const long o = (long)(y + M) * PW + x0 + M;
  const int npix = W * H, p = y * W + x0, count = min(8, W - x0);
  int8 pm[9];
#if MASK_OUT >= 1
  const uint8 lo = vload8(0, T + o), hi = vload8(0, T + PN + o);
  for (int t = 0; t < 9; ++t) {
    const int b = (t / 3 - 1 + MASK_OUT) * (2 * MASK_OUT + 1) + t % 3 - 1 + MASK_OUT;
    const uint8 bit = (b < 32 ? lo >> (uint)b : hi >> (uint)(b - 32)) & 1u;
    pm[t] = -as_int8(bit);
  }
#else
  const float tau_n2 = P[P_TAU_N] * P[P_TAU_N], tau_x = P[P_TAU_X];
  const float8 kp = LD8(ARR(G, 0) + o);
  const float8 nx = LD8(ARR(G, 1) + o), ny = LD8(ARR(G, 2) + o), nz = LD8(ARR(G, 3) + o);
  const float8 vx = LD8(ARR(G, 4) + o), vy = LD8(ARR(G, 5) + o), vz = LD8(ARR(G, 6) + o);
  const float8 bnd = tau_x * LD8(ARR(G, 7) + o), bnd2 = bnd * bnd;
  const float8 pb2 = plane_bound8(G, PN, o, PW, kp, nx, ny, nz, vx, vy, vz, P);
  const int8 hit = kp != 0.0f;
  const float8 kb = kind_base8(kp);
  for (int t = 0; t < 9; ++t) {
    const int dx = t % 3 - 1, dy = t / 3 - 1;
    pm[t] = geometry8(G, PN, o + (long)dy * PW + dx, dx, dy, kp, kb, hit, nx, ny, nz, vx, vy, vz,
                      bnd2, tau_n2, pb2);
  }
#endif
  for (int c = 0; c < NPLANES; ++c) {
    if (!plane_is_colour[c] && plane_level[c] != 3) continue;
    pixel_filter8(ARR(V, 3 * c), ARR(V, 3 * c + 1), ARR(V, 3 * c + 2), o, PW, pm,
                  plane_level[c] == 3, P, out + c * npix, p, count);
  }
}
#endif

// stages.cl coarse_merge on 8 pixels of a row per work-item (a band's row y, global row
// y + row0): the same tests and sums, in the same order, on lanes; a lane is written only
// where a plane takes the coarse value, as coarse_merge writes it.
__kernel void merge8(__global float4* filt, __global const float4* cfilt,
                     __global const float4* cgeo0, __global const float4* cgeo1,
                     __global const float4* geo0, __global const float4* geo1, int width,
                     int height, int row0, int cwidth, int cheight, int F, __constant float* P) {
  const int x0 = get_global_id(0) * 8, y = get_global_id(1);
  if (x0 >= width || y >= height) return;
  const int npix = width * height, cpix = cwidth * cheight;
  const int count = min(8, width - x0), full = count == 8;
  const float tau_n = P[P_TAU_N], tau_x = P[P_TAU_X], starved = P[P_STARVED];
  const int8 lane = (int8)(0, 1, 2, 3, 4, 5, 6, 7) + x0, in = lane < width;
  const float8 zero = 0.0f;
  // Whether any lane takes a coarse value: every lane of a level-1 plane, else where a
  // plane's window was starved (and not exactly zero) or its sample unusable.
  int8 need = (int8)(0);
  for (int c = 0; c < NPLANES; ++c) {
    if (plane_is_colour[c] || plane_level[c] >= 2) continue;
    if (plane_level[c] == 1) {
      need = (int8)(-1);
      break;
    }
    float8 fr, fg, fb, fw;
    px8(filt + c * npix + y * width, x0, full, in, &fr, &fg, &fb, &fw);
    need |= (fw == 0.0f) | ((fw < starved) & ((fr != 0.0f) | (fg != 0.0f) | (fb != 0.0f)));
  }
  if (!ANY8(need & in)) return;
  float8 pnx, pny, pnz, pk, pvx, pvy, pvz, pfp;
  px8(geo0 + y * width, x0, full, in, &pnx, &pny, &pnz, &pk);
  px8(geo1 + y * width, x0, full, in, &pvx, &pvy, &pvz, &pfp);
  const float8 fx = (convert_float8(lane) + 0.5f) / (float)F - 0.5f;
  const float fy = ((float)(y + row0) + 0.5f) / (float)F - 0.5f;
  const int8 ix = convert_int8(floor(fx));
  const int iy = (int)floor(fy);
  const float8 kb = kind_base8(pk);
  // The 2 x 2 coarse pixels around each lane; one outside the grid weighs 0 (its index 0).
  float8 wt[4];
  int8 ok[4], idx[4];
  for (int t = 0; t < 4; ++t) {
    const int8 qx = ix + (t & 1);
    const int qy = iy + (t >> 1);
    const int8 inside = (qx >= 0) & (qx < cwidth) & (int8)(qy >= 0 && qy < cheight ? -1 : 0);
    const float8 ex = fabs(fx - convert_float8(qx));
    const float ey = fabs(fy - (float)qy);
    idx[t] = select((int8)(0), qy * cwidth + qx, inside);
    wt[t] = select(zero, (1.0f - ex) * (1.0f - ey), inside);
    float8 qnx, qny, qnz, qk, qvx, qvy, qvz, qfp;
    gather8(cgeo0, idx[t], &qnx, &qny, &qnz, &qk);
    gather8(cgeo1, idx[t], &qvx, &qvy, &qvz, &qfp);
    // stages.cl geometry_agrees, lane by lane.
    int8 g = (int8)(-1);
#if HAS_NORMAL
    g &= !(1.0f - (pnx * qnx + pny * qny + pnz * qnz) > tau_n * tau_n);
#endif
#if HAS_VERTEX
    const float8 dx = qvx - pvx, dy = qvy - pvy, dz = qvz - pvz;
    const float8 bound = tau_x * pfp * (1.0f + (float)F * sqrt(ex * ex + ey * ey));
    g &= !(dx * dx + dy * dy + dz * dz > bound * bound);
#endif
    const int8 kind = (fabs(qk - pk) <= TAU_K) | (qk == kb);
    ok[t] = inside & kind & ((pk == 0.0f) | g);
  }
  for (int c = 0; c < NPLANES; ++c) {
    if (plane_is_colour[c] || plane_level[c] >= 2) continue;
    __global float4* row = filt + c * npix + y * width;
    float8 fr, fg, fb, fw;
    px8(row, x0, full, in, &fr, &fg, &fb, &fw);
    const int8 blend = (fw < starved) & ((fr != 0.0f) | (fg != 0.0f) | (fb != 0.0f));
    int8 take = in & (plane_level[c] == 1 ? (int8)(-1) : (fw == 0.0f) | blend);
    if (!ANY8(take)) continue;  // every lane keeps its value
    float8 agr = zero, agg = zero, agb = zero, aar = zero, aag = zero, aab = zero;
    float8 wg = zero, wa = zero;
    for (int t = 0; t < 4; ++t) {
      float8 vr, vg, vb, vw;
      gather8(cfilt + c * cpix, idx[t], &vr, &vg, &vb, &vw);
      const int8 use = (wt[t] != 0.0f) & (vw != 0.0f), good = use & ok[t];
      const float8 w = wt[t];
      aar = select(aar, aar + w * vr, use), aag = select(aag, aag + w * vg, use);
      aab = select(aab, aab + w * vb, use), wa = select(wa, wa + w, use);
      agr = select(agr, agr + w * vr, good), agg = select(agg, agg + w * vg, good);
      agb = select(agb, agb + w * vb, good), wg = select(wg, wg + w, good);
    }
    take &= wa != 0.0f;  // no coarse value here: the filtered one stays
    if (!ANY8(take)) continue;
    const int8 some = wg > 0.0f;
    float8 ur = select(aar / wa, agr / wg, some), ug = select(aag / wa, agg / wg, some);
    float8 ub = select(aab / wa, agb / wg, some);
    if (plane_level[c] != 1) {  // a starved window blends by accepted / P_STARVED
      const int8 mix = fw != 0.0f;
      const float8 a = fw / starved;
      ur = select(ur, a * fr + (1.0f - a) * ur, mix);
      ug = select(ug, a * fg + (1.0f - a) * ug, mix);
      ub = select(ub, a * fb + (1.0f - a) * ub, mix);
    }
    float lr[8], lg[8], lb[8];
    int lt[8];
    vstore8(ur, 0, lr), vstore8(ug, 0, lg), vstore8(ub, 0, lb), vstore8(take, 0, lt);
    for (int l = 0; l < count; ++l)
      if (lt[l]) row[x0 + l] = (float4)(lr[l], lg[l], lb[l], 1.0f);
  }
}
