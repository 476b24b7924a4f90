// SPDX-License-Identifier: Apache-2.0
// tiled.cl: the filter of filter.cl for GPUs. A work-group of TILE x TILE pixels first copies
// the guides of its tile and the window's apron (TILE + 2 RADIUS pixels square) into local
// memory, so that the geometric test of each of the window's taps reads them there instead of
// from global memory; then each work-item filters its pixel one plane at a time (few live
// registers per plane), reading the planes, intervals and descriptors through the caches.
// The same data layout as the naive set (descriptor.cl computes the descriptors), the same
// tests in the same order and the same arithmetic: results equal filter.cl's.

#ifndef TILE
#define TILE 16
#endif
#define SPAN (TILE + 2 * RADIUS)

__kernel __attribute__((reqd_work_group_size(TILE, TILE, 1))) void filter_tiled(
    __global const float4* planes, __global const float4* intv, __global const float8* desc,
    __global const float* nearb, __global const float4* geo0, __global const float4* geo1,
    __global float4* out, int width, int height, __constant float* P
#if ORIENT_PLANE >= 0
    ,
    __global const float4* O, __global float4* A
#endif
) {
  // Guides of the tile and its apron: kind (1 hit, 0 background, -1 outside the image),
  // normal, vertex.
  __local float lk[SPAN * SPAN];
  __local float lnx[SPAN * SPAN], lny[SPAN * SPAN], lnz[SPAN * SPAN];
  __local float lvx[SPAN * SPAN], lvy[SPAN * SPAN], lvz[SPAN * SPAN];
  const int lx = get_local_id(0), ly = get_local_id(1);
  const int tx0 = get_group_id(0) * TILE - RADIUS, ty0 = get_group_id(1) * TILE - RADIUS;
  for (int i = ly * TILE + lx; i < SPAN * SPAN; i += TILE * TILE) {
    const int gx = tx0 + i % SPAN, gy = ty0 + i / SPAN;
    float4 g0 = (float4)(0.0f, 0.0f, 0.0f, -1.0f), g1 = (float4)(0.0f);
    if (gx >= 0 && gx < width && gy >= 0 && gy < height) {
      g0 = geo0[gy * width + gx];
      g1 = geo1[gy * width + gx];
    }
    lk[i] = g0.w;
    lnx[i] = g0.x, lny[i] = g0.y, lnz[i] = g0.z;
    lvx[i] = g1.x, lvy[i] = g1.y, lvz[i] = g1.z;
  }
  barrier(CLK_LOCAL_MEM_FENCE);

  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;  // after the only barrier
  const int npix = width * height;
  const int p = y * width + x;
  const float tau_d2 = P[P_TAU_D] * P[P_TAU_D];
  const float tau_n = P[P_TAU_N], tau_x = P[P_TAU_X];
  const float4 g0p = geo0[p], g1p = geo1[p];
  const int c0 = (ly + RADIUS) * SPAN + lx + RADIUS;  // p in the local arrays
#if HAS_PLANE
  const float pb2 = plane_bound2(geo0, geo1, x, y, width, height, P[P_TAU_P]);
#endif
#if COVER_PLANE >= 0
  // The covered-share test on the glossy light (common.cl cover_edge): p's four neighbours,
  // -1 outside the image as in the local arrays.
  const int cover = cover_edge(g0p.w, lk[c0 - 1], lk[c0 + 1], lk[c0 - SPAN], lk[c0 + SPAN]);
#endif

  for (int c = 0; c < NPLANES; ++c) {
    if (KEEP_INACTIVE && !plane_active[c]) continue;  // the first pass's result stays in out
    const float4 vp = planes[c * npix + p];
    const float4 base = vp.w != 0.0f ? vp : (float4)(0.0f);
    float4 acc = (float4)(0.0f);  // sum of (v_q - v_p), as filter.cl
    float wsum = vp.w != 0.0f ? 1.0f : 0.0f;
    int active = plane_active[c];
    const int k = SHARED_DESC ? 0 : c;
    const float4 ip = intv[k * npix + p];
    float8 dp = desc[k * npix + p];
    dp.s7 = escaped_bound(dp.s7, ip.x, ip.y, g0p.w, P);
    const float nbp = escaped_bound(nearb[k * npix + p], ip.x, ip.y, g0p.w, P);  // OUTLIER_NEAR
    if (!SIM_GEOMETRY && ip.w == 0.0f) active = 0;
#if COVER_PLANE >= 0
    const int covers = c == COVER_PLANE && cover;
    const float cover_lp = lum(base);
#if DARK_RUN > 0
    // A thin dark line (common.cl dark_line), p's own sample usable.
    const int line = c == COVER_PLANE && vp.w != 0.0f &&
                     dark_line(planes + c * npix, geo0, x, y, width, height, cover_lp);
#endif
#endif
#if ORIENT_PLANE >= 0
    // The oriented estimate's sums (filter.cl), on ORIENT_PLANE.
    const float4 op = O[p];
    const int orient = c == ORIENT_PLANE && op.z > 0.0f;
    float4 oacc = (float4)(0.0f);
    float ows = 0.0f, ow2 = 0.0f, ol = 0.0f, ol2 = 0.0f;
#endif
    for (int dy = -RADIUS; active && dy <= RADIUS; ++dy) {
      for (int dx = -RADIUS; dx <= RADIUS; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const int l = c0 + dy * SPAN + dx;
        if (!kind_takes(g0p.w, lk[l])) continue;  // outside the image, or another kind of pixel
        if (g0p.w != 0.0f) {
#if HAS_NORMAL
          const float nd = sqrt(fmax(0.0f, 1.0f - dot(g0p.xyz, (float3)(lnx[l], lny[l], lnz[l]))));
          if (nd > tau_n) continue;
#endif
#if HAS_VERTEX
          const float fx = (float)dx, fy = (float)dy;
          const float bound = tau_x * g1p.w * (1.0f + sqrt(fx * fx + fy * fy));
          if (length((float3)(lvx[l], lvy[l], lvz[l]) - g1p.xyz) > bound) continue;
#endif
#if HAS_PLANE
          const float dpl =
              fma(g0p.z, lvz[l] - g1p.z, fma(g0p.y, lvy[l] - g1p.y, g0p.x * (lvx[l] - g1p.x)));
          if (dpl * dpl > pb2) continue;
#endif
        }
        const int q = p + dy * width + dx;
        float4 v = planes[c * npix + q];
        if (v.w == 0.0f) continue;
#if COVER_PLANE >= 0
        if (covers && cover_refuses(g0p.w, lk[l], cover_lp, lum(v))) continue;
#if DARK_RUN > 0
        if (line && lum(v) > COVER_RATIO * cover_lp + COVER_FLOOR) continue;
#endif
#endif
        float wt = 1.0f;
#if !SIM_GEOMETRY
        const int nt = OUTLIER_NEAR && abs(dx) <= NEAR_REACH && abs(dy) <= NEAR_REACH;
        wt = photometric_weight(&v, ip, dp, intv[k * npix + q], desc[k * npix + q], tau_d2,
                                nt ? nbp : dp.s7);
        if (wt == 0.0f) continue;
#endif
        acc += wt * (v - base);
        wsum += wt;
#if ORIENT_PLANE >= 0
        if (orient) {
          const float ua = (float)dx * op.x + (float)dy * op.y;
          const float ub = (float)dy * op.x - (float)dx * op.y;
          const float arg = ua * ua * P[P_ORIENT_AN] + ub * ub * P[P_ORIENT_AT];
          const float ow = arg < ORIENT_CUT ? exp(-arg) * wt : 0.0f;
          const float lq = lum(v);
          oacc += ow * (v - base);
          ows += ow, ow2 += ow * ow, ol += ow * lq, ol2 += ow * (lq * lq);
        }
#endif
      }
    }
#if ORIENT_PLANE >= 0
    if (c == ORIENT_PLANE) {
      float t;
      const float4 m = orient_result(base, acc, wsum, vp.w != 0.0f, oacc, ows, ow2, ol, ol2, op.z,
                                     P[P_STARVED], &t);
      A[p] = (float4)(m.xyz, orient && active ? t : 0.0f);
    }
#endif
    float4 r = wsum > 0.0f ? base + acc / wsum : (float4)(0.0f);
    r.w = wsum;  // the weight accepted, as filter.cl
    out[c * npix + p] = r;
  }
}
