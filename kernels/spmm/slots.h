/* Slot interpolation weights for the SPMM residual (OptiX SPMM paper, section 4.2, eq. 8).
 *
 * The light/view slot directions are projected to the plane (spmm_project) and Delaunay
 * triangulated on the host (host/spmm/triangulation.cpp). A direction d is projected the same
 * way; its 3 slots and weights are the barycentric coordinates of the enclosing triangle:
 *     (lambda1, lambda2) = T^-1 (r - v3),  lambda3 = 1 - lambda1 - lambda2        (eq. 8)
 * Triangles are found through a compact regular grid (Lagae & Dutre 2008) or, alternatively,
 * read from a precomputed hemicube table (the paper's future work, section 6).
 *
 * Outside the hull (theta > 75 deg for the Bonn slots): the projected point is moved radially
 * towards the hull centre onto the hull boundary, p' = c + (p - c) / max(1, g(p)), where
 * g(p) = max_e n_e.(p - c) / (n_e.(v_e - c)) is the hull's gauge function. The point then lies
 * on a hull edge, so the weights involve the two rim slots of that edge (third weight 0). This is
 * continuous across the hull boundary (g = 1 there, p' = p) and needs no search for the edge.
 * No attenuation: the residual keeps its rim value up to grazing (documented in README.md). */
#ifndef SPMMRT_SPMM_SLOTS_H
#define SPMMRT_SPMM_SLOTS_H
#ifndef SPMM_NO_HULL_SHORTCUT
#define SPMM_NO_HULL_SHORTCUT 0
#endif

#include "../common/trig.h"
#include "desc.h"

/* Projection of a unit direction (tangent frame, z >= 0) to the plane.
 * Equidistant: r = theta / (pi/2) along the azimuth, so the hemisphere maps to the unit disc;
 * orthographic: drop z (the paper's projection). */
SPMM_FN V2 spmm_project(V3 d, uint projection) {
  if (projection == SPMM_PROJ_ORTHOGRAPHIC) return v2(d.x, d.y);
  real s = m_sqrt(d.x * d.x + d.y * d.y);
  real theta = atan2_upper(s, d.z); /* s >= 0 (common/trig.h) */
  /* theta / s -> 1 as s -> 0; at s == 0 the point is the origin whatever k is. */
  real k = theta / m_fmax(s, (real)1e-30) * ((real)2 * SPMM_INV_PI);
  return v2(d.x * k, d.y * k);
}

/* Radial projection onto the hull (see the file comment); identity inside the hull. */
SPMM_FN V2 spmm_clamp_to_hull(SPMM_TABLES_PARAM, const DevSpmmDesc* d, V2 p) {
  real cx = (real)d->hull_cx, cy = (real)d->hull_cy;
  real dx = p.x - cx, dy = p.y - cy;
#if !SPMM_NO_HULL_SHORTCUT
  /* Well inside the hull (e.g. theta < 74 deg for the Bonn slots: 93% of cosine-distributed
   * directions), g < 1 for every edge: the loop over the hull edges (24 for the Bonn slots) is
   * skipped, with the same result (cx + dx, cy + dy). */
  if (dx * dx + dy * dy <= (real)d->hull_inner_r2) return v2(cx + dx, cy + dy);
#endif
  real g = (real)0;
  for (uint e = 0; e < d->num_hull; ++e) {
    float4 h = SPMM_FETCH_GEOM(d->hull_base + e); /* (n_x, n_y) / (n.(v_e - c)) */
    g = m_fmax(g, (real)h.x * dx + (real)h.y * dy);
  }
  real s = g > (real)1 ? (real)1 / g : (real)1;
  return v2(cx + dx * s, cy + dy * s);
}

/* Barycentric weights of p in triangle record `tri` (4 float4: T^-1 row-major; v3.xy, id1,
 * id2; id3, v1.xy; v2.xy). Returns min(lambda). */
SPMM_FN real spmm_tri_bary(SPMM_TABLES_PARAM, uint rec, V2 p, real l[3], uint ids[3]) {
  float4 r0 = SPMM_FETCH_GEOM(rec);
  float4 r1 = SPMM_FETCH_GEOM(rec + 1u);
  float4 r2 = SPMM_FETCH_GEOM(rec + 2u);
  real qx = p.x - (real)r1.x, qy = p.y - (real)r1.y;
  l[0] = (real)r0.x * qx + (real)r0.y * qy;
  l[1] = (real)r0.z * qx + (real)r0.w * qy;
  l[2] = (real)1 - l[0] - l[1];
  ids[0] = (uint)r1.z;
  ids[1] = (uint)r1.w;
  ids[2] = (uint)r2.x;
  return m_fmin(l[0], m_fmin(l[1], l[2]));
}

/* Clamp to [0, 1] and renormalize (points on the hull boundary may come out a few ulps
 * outside every triangle; the best candidate is then used). */
SPMM_FN void spmm_weights_normalize(real w[3]) {
  w[0] = m_fmax(w[0], (real)0);
  w[1] = m_fmax(w[1], (real)0);
  w[2] = m_fmax(w[2], (real)0);
  real s = w[0] + w[1] + w[2];
  real inv = s > (real)0 ? (real)1 / s : (real)0;
  w[0] *= inv;
  w[1] *= inv;
  w[2] *= inv;
}

/* Slot ids and weights of direction `dir` (material tangent frame) through the grid. Every
 * candidate of the cell is tested; the triangle with the largest min(lambda) wins (it is the
 * enclosing one when min(lambda) >= 0). */
SPMM_FN void slot_weights_grid(SPMM_TABLES_PARAM, const DevSpmmDesc* d, V3 dir, uint ids[3], real w[3]) {
  V2 p = spmm_clamp_to_hull(SPMM_TABLES, d, spmm_project(dir, d->projection));
  int n = (int)d->grid_n;
  int ix = (int)m_floor((p.x - (real)d->grid_lo_x) * (real)d->grid_inv_cell);
  int iy = (int)m_floor((p.y - (real)d->grid_lo_y) * (real)d->grid_inv_cell);
  ix = m_imin(m_imax(ix, 0), n - 1);
  iy = m_imin(m_imax(iy, 0), n - 1);
  uint cell = (uint)(iy * n + ix);
  uint list = d->grid_base + (uint)(n * n) + 1u;
  uint b = SPMM_FETCH_GRID(d->grid_base + cell), e = SPMM_FETCH_GRID(d->grid_base + cell + 1u);
  real best = (real)-1e30;
  ids[0] = ids[1] = ids[2] = 0u;
  w[0] = w[1] = w[2] = (real)0;
  for (uint k = b; k < e; ++k) {
    uint t = SPMM_FETCH_GRID(list + k);
    real l[3];
    uint id[3];
    real mn = spmm_tri_bary(SPMM_TABLES, d->tri_base + 4u * t, p, l, id);
    if (mn > best) {
      best = mn;
      ids[0] = id[0]; ids[1] = id[1]; ids[2] = id[2];
      w[0] = l[0]; w[1] = l[1]; w[2] = l[2];
      if (mn >= (real)0) break;
    }
  }
  spmm_weights_normalize(w);
}

/* Hemicube (square table over the projected plane [-1, 1]^2, nearest cell): slot ids and
 * weights precomputed on the host with slot_weights_grid at each cell centre, plus the triangle
 * containing the centre. One fetch replaces the search; the weights are piecewise constant.
 * With SPMM_DESC_HEMI_EXACT the cell's triangle record is also read and, when the direction lies
 * inside that triangle (most cells lie wholly inside one), its exact barycentric weights are
 * used (outside the hull: after the radial hull projection); otherwise (cells straddling an edge)
 * the stored weights.
 * Cell: x = id0 | id1 << 16, y = id2 | triangle << 16, z = as_uint(w0), w = as_uint(w1). */
SPMM_FN void slot_weights_hemicube(SPMM_TABLES_PARAM, const DevSpmmDesc* d, V3 dir, uint ids[3], real w[3]) {
  V2 p = spmm_project(dir, d->projection);
  int n = (int)d->hemi_n;
  real h = (real)0.5 * (real)n;
  int ix = m_imin(m_imax((int)m_floor((p.x + (real)1) * h), 0), n - 1);
  int iy = m_imin(m_imax((int)m_floor((p.y + (real)1) * h), 0), n - 1);
  uint4 c = SPMM_FETCH_HEMI(d->hemi_base + (uint)(iy * n + ix));
  ids[0] = c.x & 0xffffu;
  ids[1] = c.x >> 16;
  ids[2] = c.y & 0xffffu;
  w[0] = (real)m_as_float(c.z);
  w[1] = (real)m_as_float(c.w);
  w[2] = (real)1 - w[0] - w[1];
  if (d->flags & SPMM_DESC_HEMI_EXACT) {
    real l[3];
    uint id[3];
    uint rec = d->tri_base + 4u * (c.y >> 16);
    real mn = spmm_tri_bary(SPMM_TABLES, rec, p, l, id);
    if (mn < (real)0) {
      /* Outside the cell's triangle: beyond the hull, the radial hull projection usually lands
       * in the cell's rim triangle (the cell stores the triangle of its clamped centre). */
      V2 q = spmm_clamp_to_hull(SPMM_TABLES, d, p);
      if (q.x != p.x || q.y != p.y) mn = spmm_tri_bary(SPMM_TABLES, rec, q, l, id);
    }
    if (mn >= (real)-1e-6) {
      ids[0] = id[0]; ids[1] = id[1]; ids[2] = id[2];
      w[0] = l[0]; w[1] = l[1]; w[2] = l[2];
      spmm_weights_normalize(w);
    }
  }
}

/* The lookup the material selected when it was packed (SPMM_DESC_HEMICUBE). */
SPMM_FN void slot_weights(SPMM_TABLES_PARAM, const DevSpmmDesc* d, V3 dir, uint ids[3], real w[3]) {
  if (d->flags & SPMM_DESC_HEMICUBE)
    slot_weights_hemicube(SPMM_TABLES, d, dir, ids, w);
  else
    slot_weights_grid(SPMM_TABLES, d, dir, ids, w);
}

#endif
