// SPDX-License-Identifier: Apache-2.0
// filter.cl: the path-space similarity filter (docs/algorithm.md, Similarity). One work-item per
// pixel p averages, per plane, the usable samples q of its window that pass the tests.

__kernel void filter(__global const float4* planes, __global const float4* intv,
                     __global const float8* desc, __global const float* nearb,
                     __global const float4* geo0, __global const float4* geo1, __global float4* out,
                     int width, int height, __constant float* P
#if ORIENT_PLANE >= 0
                     ,
                     __global const float4* O, __global float4* A
#endif
) {
  int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const int npix = width * height;
  const int p = y * width + x;
  const float tau_d2 = P[P_TAU_D] * P[P_TAU_D];
  const float tau_n = P[P_TAU_N], tau_x = P[P_TAU_X];
  const float4 g0p = geo0[p], g1p = geo1[p];
#if HAS_PLANE
  const float pb2 = plane_bound2(geo0, geo1, x, y, width, height, P[P_TAU_P]);
#endif

  // Sums of (v_q - v_p): a window of equal values averages to exactly v_p.
  float4 base[NPLANES];
  float4 acc[NPLANES];
  float wsum[NPLANES];
  int active[NPLANES];  // 0: this plane is copied, not filtered
  float4 ip[NPLANES];
  float8 dp[NPLANES];
  float nbp[NPLANES];  // the near bound (OUTLIER_NEAR)
  for (int c = 0; c < NPLANES; ++c) {
    float4 v = planes[c * npix + p];
    base[c] = v.w != 0.0f ? v : (float4)(0.0f);
    acc[c] = (float4)(0.0f);
    wsum[c] = v.w != 0.0f ? 1.0f : 0.0f;
    active[c] = plane_active[c];
    int k = SHARED_DESC ? 0 : c;
    ip[c] = intv[k * npix + p];
    dp[c] = desc[k * npix + p];
    dp[c].s7 = escaped_bound(dp[c].s7, ip[c].x, ip[c].y, g0p.w, P);
    nbp[c] = escaped_bound(nearb[k * npix + p], ip[c].x, ip[c].y, g0p.w, P);
    if (!SIM_GEOMETRY && ip[c].w == 0.0f) active[c] = 0;
  }

#if COVER_PLANE >= 0
  // The covered-share test on the glossy light (common.cl cover_edge): p's four neighbours.
  const int cover =
      cover_edge(g0p.w, x > 0 ? geo0[p - 1].w : -1.0f, x < width - 1 ? geo0[p + 1].w : -1.0f,
                 y > 0 ? geo0[p - width].w : -1.0f, y < height - 1 ? geo0[p + width].w : -1.0f);
  const float cover_lp = lum(base[COVER_PLANE]);
#if DARK_RUN > 0
  // A thin dark line (common.cl dark_line), p's own sample usable.
  const int line = planes[COVER_PLANE * npix + p].w != 0.0f &&
                   dark_line(planes + COVER_PLANE * npix, geo0, x, y, width, height, cover_lp);
#endif
#endif
#if ORIENT_PLANE >= 0
  // The oriented estimate's sums over ORIENT_PLANE's accepted samples (common.cl
  // orient_result).
  const float4 op = O[p];
  const int orient = op.z > 0.0f;
  float4 oacc = (float4)(0.0f);
  float ows = 0.0f, ow2 = 0.0f, ol = 0.0f, ol2 = 0.0f;
#endif
  const int y0 = max(y - RADIUS, 0), y1 = min(y + RADIUS, height - 1);
  const int x0 = max(x - RADIUS, 0), x1 = min(x + RADIUS, width - 1);
  for (int yy = y0; yy <= y1; ++yy) {
    for (int xx = x0; xx <= x1; ++xx) {
      const int q = yy * width + xx;
      if (q == p) continue;
      // Geometry, shared by every plane: same kind of pixel, normals, vertex distance.
      const float4 g0q = geo0[q];
      if (!kind_takes(g0p.w, g0q.w)) continue;
      if (g0p.w != 0.0f) {
#if HAS_NORMAL
        float nd = sqrt(fmax(0.0f, 1.0f - dot(g0p.xyz, g0q.xyz)));
        if (nd > tau_n) continue;
#endif
#if HAS_VERTEX
        const float4 g1q = geo1[q];
        float dx = (float)(xx - x), dy = (float)(yy - y);
        float bound = tau_x * g1p.w * (1.0f + sqrt(dx * dx + dy * dy));
        if (length(g1q.xyz - g1p.xyz) > bound) continue;
#endif
#if HAS_PLANE
        const float dpl =
            fma(g0p.z, g1q.z - g1p.z, fma(g0p.y, g1q.y - g1p.y, g0p.x * (g1q.x - g1p.x)));
        if (dpl * dpl > pb2) continue;
#endif
      }
      for (int c = 0; c < NPLANES; ++c) {
        if (!active[c]) continue;
        float4 v = planes[c * npix + q];
        if (v.w == 0.0f) continue;
#if COVER_PLANE >= 0
        if (c == COVER_PLANE && cover && cover_refuses(g0p.w, g0q.w, cover_lp, lum(v))) continue;
#if DARK_RUN > 0
        if (c == COVER_PLANE && line && lum(v) > COVER_RATIO * cover_lp + COVER_FLOOR) continue;
#endif
#endif
        float wt = 1.0f;
#if !SIM_GEOMETRY
        const int k = SHARED_DESC ? 0 : c;
        const int nt = OUTLIER_NEAR && abs(xx - x) <= NEAR_REACH && abs(yy - y) <= NEAR_REACH;
        wt = photometric_weight(&v, ip[c], dp[c], intv[k * npix + q], desc[k * npix + q], tau_d2,
                                nt ? nbp[c] : dp[c].s7);
        if (wt == 0.0f) continue;
#endif
        acc[c] += wt * (v - base[c]);
        wsum[c] += wt;
#if ORIENT_PLANE >= 0
        if (c == ORIENT_PLANE && orient) {
          const float ua = (float)(xx - x) * op.x + (float)(yy - y) * op.y;
          const float ub = (float)(yy - y) * op.x - (float)(xx - x) * op.y;
          const float arg = ua * ua * P[P_ORIENT_AN] + ub * ub * P[P_ORIENT_AT];
          const float ow = arg < ORIENT_CUT ? exp(-arg) * wt : 0.0f;
          const float lq = lum(v);
          oacc += ow * (v - base[c]);
          ows += ow, ow2 += ow * ow, ol += ow * lq, ol2 += ow * (lq * lq);
        }
#endif
      }
    }
  }
#if ORIENT_PLANE >= 0
  {
    const int c = ORIENT_PLANE;
    float t;
    const float4 m = orient_result(base[c], acc[c], wsum[c], planes[c * npix + p].w != 0.0f, oacc,
                                   ows, ow2, ol, ol2, op.z, P[P_STARVED], &t);
    A[p] = (float4)(m.xyz, orient && active[c] ? t : 0.0f);
  }
#endif
  for (int c = 0; c < NPLANES; ++c) {
    if (KEEP_INACTIVE && !plane_active[c]) continue;  // the first pass's result stays in out
    float4 r = wsum[c] > 0.0f ? base[c] + acc[c] / wsum[c] : (float4)(0.0f);
    r.w = wsum[c];  // the weight accepted (stages.cl coarse_merge reads it); 0: unusable
    out[c * npix + p] = r;
  }
}
