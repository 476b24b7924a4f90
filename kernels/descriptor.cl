// SPDX-License-Identifier: Apache-2.0
// descriptor.cl: per plane and pixel, the 5x5 radiance interval and the Fourier histogram
// descriptor (docs/algorithm.md, Descriptor). One work-item per pixel.

// Per row y of plane c (global ids 0 and 1): sum and count of the usable luminances, for
// the frame mean behind eps_abs. out[c * height + y].
__kernel void row_sums(__global const float4* planes, __global float2* out, int width, int height) {
  int y = get_global_id(0), c = get_global_id(1);
  if (y >= height) return;
  __global const float4* plane = planes + c * width * height;
  out += c * height;
  float s = 0.0f, n = 0.0f;
  for (int x = 0; x < width; ++x) {
    float4 v = plane[y * width + x];
    if (v.w != 0.0f) {
      s += lum(v);
      n += 1.0f;
    }
  }
  out[y] = (float2)(s, n);
}

// intv: (lo, hi, luminance at p, 1) or all 0 when the window has no usable sample.
// desc: D_0..D_6 (docs/algorithm.md, Descriptor), s7 the outlier bound (the k_out rule).
// planes + src is the plane to describe; intv + dst and desc + dst receive the result. With
// bykind (Params::kindStats) a tap counts only where its kind is p's (geo0's w, kind_takes).
// With drop2 (prepare.cpp leaveOut 2) the bound leaves the two largest samples out where the
// third is under the bound that gives. nearb: the bound of the samples within p's 5x5 (with
// OUTLIER_NEAR the window less its largest sample, else the bound).
__kernel void descriptor(__global const float4* planes, int src, __global float4* intv,
                         __global float8* desc, __global float* nearb, int dst, int width,
                         int height, float eps_abs, __constant float* P,
                         __global const float4* geo0, int bykind, int drop2) {
  int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  __global const float4* plane = planes + src;
  intv += dst;
  desc += dst;
  nearb += dst;
  const int p = y * width + x;

  // The 25 taps, unusable or outside the image as +inf so that they sort last.
  float a[32];
  float w[25];
  int n = 0;
  float sum = 0.0f;
#pragma unroll
  for (int t = 0; t < 32; ++t) a[t] = INFINITY;
#pragma unroll
  for (int t = 0; t < 25; ++t) {
    int xx = x + t % 5 - 2, yy = y + t / 5 - 2;
    float v = INFINITY;
    if (xx >= 0 && xx < width && yy >= 0 && yy < height) {
      float4 s = plane[yy * width + xx];
      if (s.w != 0.0f && (!bykind || kind_takes(geo0[p].w, geo0[yy * width + xx].w))) {
        v = lum(s);
        sum += v;
        ++n;
      }
    }
    a[t] = v;
    w[t] = v;
  }
  if (n == 0) {
    intv[p] = (float4)(0.0f);
    desc[p] = (float8)(0.0f);
    nearb[p] = 0.0f;
    return;
  }
  // Bitonic sorting network on 32 entries.
#pragma unroll
  for (int k = 2; k <= 32; k <<= 1) {
#pragma unroll
    for (int j = k >> 1; j > 0; j >>= 1) {
#pragma unroll
      for (int i = 0; i < 32; ++i) {
        int l = i ^ j;
        if (l > i) {
          float lo = fmin(a[i], a[l]), hi = fmax(a[i], a[l]);
          int up = (i & k) == 0;
          a[i] = up ? lo : hi;
          a[l] = up ? hi : lo;
        }
      }
    }
  }
  const float med = a[n / 2];
  const float mean = sum / (float)n;
  const float iqr = a[min((3 * n) / 4, n - 1)] - a[n / 4];
  float h = fabs(med - mean);
  h = fmax(h, P[P_KAPPA] * 0.5f * iqr);
  h = fmax(h, eps_abs + P[P_EPS_REL] * fabs(med));
  const float lo = med - h, hi = med + h;
  // The outlier bound, as describe() in the reference.
  float bound = hi + P[P_K_OUT] * (hi - lo);
  float nbound = bound;  // the near bound (OUTLIER_NEAR)
#if OUTLIER_LOO || OUTLIER_NEAR
  if (n >= 2) {  // the window less its largest sample
    const int m = n - 1;
    const float med1 = a[m / 2];
    const float mean1 = (sum - a[n - 1]) / (float)m;
    float h1 = fabs(med1 - mean1);
    h1 = fmax(h1, P[P_KAPPA] * 0.5f * (a[min((3 * m) / 4, m - 1)] - a[m / 4]));
    h1 = fmax(h1, eps_abs + P[P_EPS_REL] * fabs(med1));
    const float lo1 = med1 - h1, hi1 = med1 + h1;
    const float b1 = hi1 + P[P_K_OUT] * (hi1 - lo1);
    if (OUTLIER_NEAR) nbound = b1;
    if (OUTLIER_LOO) bound = b1;
  }
#endif
#if OUTLIER_LOO
  if (drop2 && n >= 3) {  // less its two largest, where the third is under their bound
    const int m = n - 2;
    const float med2 = a[m / 2];
    const float mean2 = (sum - (a[n - 2] + a[n - 1])) / (float)m;
    float h2 = fabs(med2 - mean2);
    h2 = fmax(h2, P[P_KAPPA] * 0.5f * (a[min((3 * m) / 4, m - 1)] - a[m / 4]));
    h2 = fmax(h2, eps_abs + P[P_EPS_REL] * fabs(med2));
    const float lo2 = med2 - h2, hi2 = med2 + h2;
    const float b2 = hi2 + P[P_K_OUT] * (hi2 - lo2);
    if (a[n - 3] <= b2) bound = b2;
  }
#endif

  // Fourier coefficients c_1..c_4 of the inlier histogram on the circle.
  float2 c1 = (float2)(0.0f), c2 = c1, c3 = c1, c4 = c1;
  int m = 0;
  const float scale = TWO_PI / (hi - lo);
#pragma unroll
  for (int t = 0; t < 25; ++t) {
    float v = w[t];
    if (v >= lo && v <= hi) {
      float cs;
      float sn = sincos((v - lo) * scale, &cs);
      float2 z1 = (float2)(cs, -sn);
      float2 z2 = cmul(z1, z1);
      c1 += z1;
      c2 += z2;
      c3 += cmul(z2, z1);
      c4 += cmul(z2, z2);
      ++m;
    }
  }
  const float inv = 1.0f / (float)m;
  c1 *= inv;
  c2 *= inv;
  c3 *= inv;
  c4 *= inv;
  // Phase removal: u = conj(c1) / |c1|, c'_k = c_k u^k.
  const float mag = length(c1);
  float2 u = mag < 1e-3f ? (float2)(1.0f, 0.0f) : (float2)(c1.x / mag, -c1.y / mag);
  float2 u2 = cmul(u, u);
  c2 = cmul(c2, u2);
  c3 = cmul(c3, cmul(u2, u));
  c4 = cmul(c4, cmul(u2, u2));
#if DESC_LITERAL
  const float s = 1.0f / fmax(mag, 0.1f);
  desc[p] = (float8)(0.0f, c2.x * s, c2.y * s, c3.x * s, c3.y * s, c4.x * s, c4.y * s, bound);
#else
  desc[p] = (float8)(mag, c2.x, c2.y, c3.x, c3.y, c4.x, c4.y, bound);
#endif
  intv[p] = (float4)(lo, hi, w[12] == INFINITY ? 0.0f : w[12], 1.0f);
  nearb[p] = OUTLIER_NEAR ? nbound : bound;
}
