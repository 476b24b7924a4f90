// SPDX-License-Identifier: Apache-2.0
// stages.cl: the stages around the similarity filter that every kernel set shares
// (docs/algorithm.md): the colour planes' pixel filter, and the coarse level's merge after the
// full-resolution filter (coarse_merge; its grid is made on the host, prepare.cpp downsample).
// Planes are float4 with w = 1 for a usable sample.

// The geometric test of the filter (docs/algorithm.md, similarity steps 2 to 4) between pixel p and
// a sample q `dist` pixels away; pb2: the plane test's squared bound at p (common.cl
// plane_bound2), INFINITY for none.
inline int geometry_agrees(float4 g0p, float4 g1p, float4 g0q, float4 g1q, float dist, float tau_n,
                           float tau_x, float pb2) {
  if (!kind_takes(g0p.w, g0q.w)) return 0;
  if (g0p.w == 0.0f) return 1;
    // Squared, as the fast kernels test: sqrt(max(0, 1 - n.n')) <= tau_n, |x' - x| <= bound.
#if HAS_NORMAL
  if (1.0f - (g0p.x * g0q.x + g0p.y * g0q.y + g0p.z * g0q.z) > tau_n * tau_n) return 0;
#endif
#if HAS_VERTEX
  const float ex = g1q.x - g1p.x, ey = g1q.y - g1p.y, ez = g1q.z - g1p.z;
  const float bound = tau_x * g1p.w * (1.0f + dist);
  if (ex * ex + ey * ey + ez * ez > bound * bound) return 0;
#if HAS_PLANE
  const float dpl = fma(g0p.z, ez, fma(g0p.y, ey, g0p.x * ex));
  if (dpl * dpl > pb2) return 0;
#endif
#endif
  return 1;
}

#if EMIT_EDGE > 0
// The emission plane pl at (x, y) for straight_edge: 1 lit, 0 usable and unlit, -1 unusable or
// outside the image.
inline int emit_state(__global const float4* pl, int x, int y, int width, int height) {
  if (x < 0 || x >= width || y < 0 || y >= height) return -1;
  const float4 v = pl[y * width + x];
  return v.w == 0.0f ? -1 : (v.x > 0.0f || v.y > 0.0f || v.z > 0.0f ? 1 : 0);
}
// A light's straight edge at (x, y) (engine/src/prepare.hpp straightEdge): 1 where the run of
// 2 EMIT_EDGE + 1 pixels along the column takes the edge, 2 where the row's does, else 0.
inline int straight_edge(__global const float4* pl, int x, int y, int width, int height,
                         __constant float* P) {
  for (int axis = 0; axis < 2; ++axis) {
    // on, off: the run d pixels across (index d + EDGE_REACH) all lit and even, all unlit.
    int on[2 * EDGE_REACH + 1], off[2 * EDGE_REACH + 1], usable = 1, own_lit = 0;
    float level = 0.0f;  // the lit runs' largest luminance within reach
    for (int d = -EDGE_REACH; d <= EDGE_REACH; ++d) {
      int a = 1, b = 1;
      float lo = 0.0f, hi = 0.0f;
      for (int i = -EMIT_EDGE; i <= EMIT_EDGE; ++i) {
        const int xx = axis == 0 ? x + d : x + i, yy = axis == 0 ? y + i : y + d;
        const int s = emit_state(pl, xx, yy, width, height);
        a &= s == 1;
        b &= s == 0;
        if (d == 0) usable &= s >= 0;
        if (a) {  // every pixel so far lit, so inside the image
          const float l = lum(pl[yy * width + xx]);
          lo = i == -EMIT_EDGE ? l : fmin(lo, l), hi = i == -EMIT_EDGE ? l : fmax(hi, l);
        }
      }
      on[d + EDGE_REACH] = a && hi <= EDGE_EVEN * lo, off[d + EDGE_REACH] = b;
      if (d == 0) own_lit = a;
      if (d != 0 && on[d + EDGE_REACH]) level = fmax(level, hi);
    }
    if (!usable || own_lit || off[EDGE_REACH]) continue;
    int low_on = 0, low_off = 0, high_on = 0, high_off = 0;
    for (int d = 1; d <= EDGE_REACH; ++d) {
      low_on |= on[EDGE_REACH - d], low_off |= off[EDGE_REACH - d];
      high_on |= on[EDGE_REACH + d], high_off |= off[EDGE_REACH + d];
    }
    if (!((low_off && high_on) || (low_on && high_off))) continue;
    if (P[P_SAMPLES] >= (float)EDGE_SPREAD_SAMPLES) {
      // the pixel's own run one share of the light (usable, so inside the image)
      float m = 0.0f, ss = 0.0f;
      for (int i = -EMIT_EDGE; i <= EMIT_EDGE; ++i)
        m += lum(pl[axis == 0 ? (y + i) * width + x : y * width + x + i]);
      m /= (float)(2 * EMIT_EDGE + 1);
      for (int i = -EMIT_EDGE; i <= EMIT_EDGE; ++i) {
        const float e = lum(pl[axis == 0 ? (y + i) * width + x : y * width + x + i]) - m;
        ss += e * e;
      }
      if (ss * P[P_SAMPLES] > EDGE_SPREAD * (float)(2 * EMIT_EDGE) * fmax(m * (level - m), 0.0f))
        continue;
    }
    return axis + 1;
  }
  return 0;
}
#endif

// The colour planes through a 3x3 Gaussian (Params::pixelSigma; weights P_PIXEL_W1, W2) over the
// neighbours that pass the geometric test: at 1 spp a colour plane is a point sample per
// pixel, where the reference averages the pixel's footprint. After the filter, which copies
// them through: reads the unfiltered `planes`, writes the colour planes of `out`. The
// emission (plane level 3) through its own 3x3 Gaussian (Params::emissionSigma; P_EMIT_W1,
// W2) over every neighbour: a light's edge at 1 spp is which pixels' samples hit the light.
__kernel void pixel_filter(__global const float4* planes, __global const float4* geo0,
                           __global const float4* geo1, __global float4* out, int width, int height,
                           __constant float* P) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const int npix = width * height, p = y * width + x;
  const float tau_n = P[P_TAU_N], tau_x = P[P_TAU_X];
  const float w1 = P[P_PIXEL_W1], w2 = P[P_PIXEL_W2], e1 = P[P_EMIT_W1], e2 = P[P_EMIT_W2];
  const float l1 = P[P_LIGHT_W1], l2 = P[P_LIGHT_W2];
  const float4 g0p = geo0[p], g1p = geo1[p];
#if HAS_PLANE
  const float pb2 = plane_bound2(geo0, geo1, x, y, width, height, P[P_TAU_P]);
#else
  const float pb2 = INFINITY;
#endif
  // Without branches, so that the work-items of a row run as vector lanes: taps outside the
  // image read a clamped address with weight 0.
  float wt[9], wa[9], wl[9];  // wa: the emission's, without the geometric tests; wl: lit
  int tap[9];
  for (int t = 0; t < 9; ++t) {
    const int dx = t % 3 - 1, dy = t / 3 - 1;
    const int xx = clamp(x + dx, 0, width - 1), yy = clamp(y + dy, 0, height - 1);
    const int inside = xx == x + dx && yy == y + dy;
    const int diagonal = dx != 0 && dy != 0;
    tap[t] = yy * width + xx;
    const int agree = geometry_agrees(g0p, g1p, geo0[tap[t]], geo1[tap[t]],
                                      diagonal ? M_SQRT2_F : 1.0f, tau_n, tau_x, pb2);
    wt[t] = t == 4 ? 1.0f : (inside && agree ? (diagonal ? w2 : w1) : 0.0f);
    wa[t] = t == 4 ? 1.0f : (inside ? (diagonal ? e2 : e1) : 0.0f);
    wl[t] = t == 4 ? 1.0f : (inside ? (diagonal ? l2 : l1) : 0.0f);
  }
  for (int c = 0; c < NPLANES; ++c) {
    if (!plane_is_colour[c] && plane_level[c] != 3) continue;
    const int alone = plane_level[c] == 3;
#if EMIT_EDGE > 0
    if (alone) {  // at a light's straight edge the mean of the pixel's run, from its first
      const int axis = straight_edge(planes + c * npix, x, y, width, height, P);
      if (axis > 0) {
        float4 acc = (float4)(0.0f);
        for (int i = -EMIT_EDGE; i <= EMIT_EDGE; ++i)
          acc += planes[c * npix + (axis == 1 ? (y + i) * width + x : p + i)];
        float4 r = acc / (float)(2 * EMIT_EDGE + 1);
        r.w = 1.0f;
        out[c * npix + p] = r;
        continue;
      }
    }
#endif
    const float4 own = planes[c * npix + p];
    const int lit = alone && own.w != 0.0f && (own.x > 0.0f || own.y > 0.0f || own.z > 0.0f);
    float4 acc = (float4)(0.0f);
    float wsum = 0.0f;
    for (int t = 0; t < 9; ++t) {
      const float4 v = planes[c * npix + tap[t]];
      const float w = v.w != 0.0f ? (lit ? wl[t] : alone ? wa[t] : wt[t]) : 0.0f;
      acc += w * v;
      wsum += w;
    }
    float4 r = wsum > 0.0f ? acc / wsum : (float4)(0.0f);
    r.w = wsum > 0.0f ? 1.0f : 0.0f;
    out[c * npix + p] = r;
  }
}

// The edge blend, last before the recombination: every plane of plane_edge through a 3x3
// Gaussian (Params::edgeSigma; P_EDGE_W1, W2, on the indirect light of plane_edge 2
// Params::edgeSigmaIndirect, P_EDGEI_W1, W2) over every usable neighbour, across edges, as
// the renderer's pixel filter mixes the two sides of a geometric edge in a pixel. Reads the
// filtered planes `in`, writes `out`; a pixel keeps its own w, and an unusable one its value.
// As the filter, v_p + sum w (v_q - v_p) / sum w: a region of equal values keeps them exactly.

// One tap of edge_blend: its weight where the tap is usable, times its value less the
// pixel's own, into acc and wsum.
inline void edge_tap(float4 v, float wt, float4 own, float4* acc, float* wsum) {
  const float w = v.w != 0.0f ? wt : 0.0f;
  *acc += w * (w != 0.0f ? v - own : (float4)(0.0f));
  *wsum += w;
}

__kernel void edge_blend(__global const float4* in, __global float4* out, int width, int height,
                         __constant float* P) {
  // One work-item per pixel and plane, the 3x3 unrolled; taps outside the image read the
  // nearest row or column with weight 0.
  const int x = get_global_id(0), y = get_global_id(1), c = get_global_id(2);
  if (x >= width || y >= height) return;
  const int npix = width * height;
  __global const float4* row = in + c * npix + y * width;
  const float4 own = row[x];
  if (!plane_edge[c]) {  // the same for the whole work-group
    out[c * npix + y * width + x] = own;
    return;
  }
  const int ind = plane_edge[c] == 2;
  const float w1 = P[ind ? P_EDGEI_W1 : P_EDGE_W1], w2 = P[ind ? P_EDGEI_W2 : P_EDGE_W2];
  const int left = x > 0, up = y > 0;
  const int right = x + 1 < width, down = y + 1 < height;
  const int xl = x - left, xr = x + right;
  __global const float4* ru = row - (up ? width : 0);
  __global const float4* rd = row + (down ? width : 0);
  float4 acc = (float4)(0.0f);
  float wsum = 0.0f;
  // In the reference's order: the rows from the top, each from the left.
  edge_tap(ru[xl], up && left ? w2 : 0.0f, own, &acc, &wsum);
  edge_tap(ru[x], up ? w1 : 0.0f, own, &acc, &wsum);
  edge_tap(ru[xr], up && right ? w2 : 0.0f, own, &acc, &wsum);
  edge_tap(row[xl], left ? w1 : 0.0f, own, &acc, &wsum);
  edge_tap(own, 1.0f, own, &acc, &wsum);
  edge_tap(row[xr], right ? w1 : 0.0f, own, &acc, &wsum);
  edge_tap(rd[xl], down && left ? w2 : 0.0f, own, &acc, &wsum);
  edge_tap(rd[x], down ? w1 : 0.0f, own, &acc, &wsum);
  edge_tap(rd[xr], down && right ? w2 : 0.0f, own, &acc, &wsum);
  // An unusable pixel keeps its value (its own weight is 0, and nothing is added to it).
  float4 r = own.w != 0.0f ? own + acc / wsum : own;
  r.w = own.w;
  out[c * npix + y * width + x] = r;
}

// Back to full resolution, after the filter (one work-item per pixel of a band starting at
// global row row0): each light plane's coarse result, interpolated bilinearly from the 2 x 2
// coarse pixels around the pixel over those whose geometry passes the test against its own
// (at the distance of the coarse pixel's centre), or over all four where none does. A
// level-1 plane takes it as it is. A level-0 plane keeps its filtered value where the window
// accepted at least P_STARVED samples (the weight the filter left in w) and blends towards
// the coarse value by accepted / P_STARVED below that: a lone firefly or a starved window
// takes the coarse level's estimate, where its energy was averaged (on geometry of its own
// when a coarse pixel has it, else from all four: a firefly on a thin object too). An exact
// zero (every accepted sample zero: a light that does not reach here) is kept, and an
// unusable sample is repaired from the coarse value. Colour planes pass.
__kernel void coarse_merge(__global float4* filt, __global const float4* cfilt,
                           __global const float4* cgeo0, __global const float4* cgeo1,
                           __global const float4* geo0, __global const float4* geo1, int width,
                           int height, int row0, int cwidth, int cheight, int F,
                           __constant float* P) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const int npix = width * height, cpix = cwidth * cheight, p = y * width + x;
  const float tau_n = P[P_TAU_N], tau_x = P[P_TAU_X], starved = P[P_STARVED];
  const float fx = ((float)x + 0.5f) / (float)F - 0.5f;
  const float fy = ((float)(y + row0) + 0.5f) / (float)F - 0.5f;
  const int ix = (int)floor(fx), iy = (int)floor(fy);
  // Most windows are well supported: the coarse value is read only where a plane needs it.
  int need = 0;
  for (int c = 0; c < NPLANES; ++c) {
    if (plane_is_colour[c] || plane_level[c] >= 2) continue;
    const float4 f = filt[c * npix + p];
    need |= plane_level[c] == 1 || f.w == 0.0f ||
            (f.w < starved && (f.x != 0.0f || f.y != 0.0f || f.z != 0.0f));
  }
  if (!need) return;
  const float4 g0p = geo0[p], g1p = geo1[p];
  float wt[4];
  int ok[4], idx[4];
  for (int t = 0; t < 4; ++t) {
    const int qx = ix + (t & 1), qy = iy + (t >> 1);
    wt[t] = 0.0f, ok[t] = 0, idx[t] = 0;
    if (qx < 0 || qx >= cwidth || qy < 0 || qy >= cheight) continue;
    const float ex = fabs(fx - (float)qx), ey = fabs(fy - (float)qy);
    const int q = qy * cwidth + qx;
    idx[t] = q;
    wt[t] = (1.0f - ex) * (1.0f - ey);
    ok[t] = geometry_agrees(g0p, g1p, cgeo0[q], cgeo1[q], (float)F * sqrt(ex * ex + ey * ey), tau_n,
                            tau_x, INFINITY);  // no plane test: a coarse position is a block's mean
  }
  for (int c = 0; c < NPLANES; ++c) {
    if (plane_is_colour[c] || plane_level[c] >= 2) continue;
    const float4 f = filt[c * npix + p];
    const int blend = f.w < starved && (f.x != 0.0f || f.y != 0.0f || f.z != 0.0f);
    if (plane_level[c] != 1 && f.w != 0.0f && !blend) continue;  // kept as it is
    float4 ag = (float4)(0.0f), aa = (float4)(0.0f);
    float wg = 0.0f, wa = 0.0f;
    for (int t = 0; t < 4; ++t) {
      if (wt[t] == 0.0f) continue;
      const float4 v = cfilt[c * cpix + idx[t]];
      if (v.w == 0.0f) continue;
      aa += wt[t] * v;
      wa += wt[t];
      if (!ok[t]) continue;
      ag += wt[t] * v;
      wg += wt[t];
    }
    if (wa == 0.0f) continue;  // no coarse value here: the filtered one stays
    const float4 up = wg > 0.0f ? ag / wg : aa / wa;
    float4 r = up;
    if (plane_level[c] != 1 && f.w != 0.0f) {
      const float a = f.w / starved;
      r = a * f + (1.0f - a) * up;
    }
    r.w = 1.0f;
    filt[c * npix + p] = r;
  }
}
