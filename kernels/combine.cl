// SPDX-License-Identifier: Apache-2.0
// combine.cl: demodulation before the filter, recombination after it (docs/algorithm.md,
// Components).
// Planes are float4 with w = 1 for a usable sample, 0 for one excluded from every average.

// Beauty-and-albedo stacks: plane 0 holds the beauty, plane 1 the albedo; rewrites them in
// place as E = beauty / m and m, where m is the albedo with near-black channels set to 1.
__kernel void demodulate(__global float4* planes, int npix) {
  int i = get_global_id(0);
  if (i >= npix) return;
  float4 b = planes[i];
  float4 a = planes[npix + i];
  float4 m = (float4)(a.x >= MIN_COLOUR ? a.x : 1.0f, a.y >= MIN_COLOUR ? a.y : 1.0f,
                      a.z >= MIN_COLOUR ? a.z : 1.0f, 1.0f);
  if (a.w == 0.0f) m = (float4)(1.0f);
  planes[npix + i] = m;
  planes[i] = b.w != 0.0f ? (float4)(b.x / m.x, b.y / m.y, b.z / m.z, 1.0f) : (float4)(0.0f);
}

// Sum over lights of light * colour (colour 1 when the light has none), at pixel i.
inline float4 sum_components(__global const float4* planes, int npix, int i, int* all_valid) {
  float4 s = (float4)(0.0f);
  *all_valid = 1;
  for (int c = 0; c < NPLANES; ++c) {
    if (plane_is_colour[c]) continue;
    float4 v = planes[c * npix + i];
    int k = plane_colour_of[c];
    float4 m = k >= 0 ? planes[k * npix + i] : (float4)(1.0f);
    if (v.w == 0.0f || m.w == 0.0f) *all_valid = 0;
    s += v * m;
  }
  return s;
}

// residual = beauty - sum of components: what the passes do not explain (rounding, passes
// that were not read). Added back unfiltered, so a filter that changes nothing changes nothing.
// Zero where any input sample is unusable, so that nothing non-finite reaches the output.
__kernel void residual(__global const float4* beauty, __global const float4* planes,
                       __global float4* res, int npix) {
  int i = get_global_id(0);
  if (i >= npix) return;
  int ok;
  float4 s = sum_components(planes, npix, i, &ok);
  float4 b = beauty[i];
  res[i] = (ok && b.w != 0.0f) ? (float4)(b.x - s.x, b.y - s.y, b.z - s.z, 0.0f) : (float4)(0.0f);
}

// out = sum over lights of F(light) * F(colour) + residual, clamped at 0.
__kernel void combine(__global const float4* filtered, __global const float4* res,
                      __global float4* out, int npix) {
  int i = get_global_id(0);
  if (i >= npix) return;
  int ok;
  float4 s = sum_components(filtered, npix, i, &ok) + res[i];
  out[i] = (float4)(fmax(s.x, 0.0f), fmax(s.y, 0.0f), fmax(s.z, 0.0f), 0.0f);
}

// The oriented estimate of plane c blended in by its weight (A.w).
__kernel void orient_blend(__global float4* filt, __global const float4* A, int c, int npix) {
  int i = get_global_id(0);
  if (i >= npix) return;
  const float4 a = A[i];
  if (!(a.w > 0.0f)) return;
  const float4 f = filt[c * npix + i];
  filt[c * npix + i] = (float4)(f.xyz + a.w * (a.xyz - f.xyz), f.w);
}
