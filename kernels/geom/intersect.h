/* Robust ray/primitive tests shared by the kernels and the host.
 *
 *  - Watertight ray/triangle intersection: Woop, Benthin, Wald 2013, "Watertight Ray/Triangle
 *    Intersection", JCGT 2(1) 65-82 (Listing 1 / Section 3). No gaps on shared edges or vertices
 *    of a mesh: both triangles evaluate bit-identical edge functions for a shared edge.
 *  - Self-intersection offset for spawned rays: Waechter & Binder 2019, "A Fast and Robust Method
 *    for Avoiding Self-Intersection", Ray Tracing Gems ch. 6, Listing 6-1.
 *  - Conservative ray/box slab test: Ize 2013, "Robust BVH Ray Traversal", JCGT 2(2) 12-27
 *    (tmax of each slab scaled by 1 + 2 ulp, Section 3).
 *
 * Floating-point contraction must stay off: an FMA evaluates a shared edge's function with a
 * different rounding in the two adjacent triangles and reopens the gaps the watertight test
 * closes. OpenCL C defaults FP_CONTRACT to ON, so it is switched off here (C++ ISO mode in GCC
 * already defaults to -ffp-contract=off). */
#ifndef SPMMRT_GEOM_INTERSECT_H
#define SPMMRT_GEOM_INTERSECT_H

#include "ray.h"

#ifdef SPMM_DEVICE
#pragma OPENCL FP_CONTRACT OFF
/* The watertight test falls back to double for the exact-zero edge function case (Woop et al.,
 * Section 3.3). Where the device lacks fp64 the fallback is left out; the test then still has
 * no gaps (zero edge values are accepted by both neighbours) but may report either triangle. */
#if defined(cl_khr_fp64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#define SPMM_WT_DOUBLE_FALLBACK 1
#endif
#else
#define SPMM_WT_DOUBLE_FALLBACK 1
#endif

/* Component k (0, 1, 2) of a V3 without array indexing (V3 is a plain struct). */
SPMM_FN real v3_comp(V3 a, int k) { return k == 0 ? a.x : (k == 1 ? a.y : a.z); }

/* Per-ray precomputation of the watertight test (Woop et al., Section 3.1): the dimension kz
 * where |d| is largest becomes z, kx/ky the others (swapped when d[kz] < 0 to keep the
 * winding), and the shear constants that map d to (0, 0, 1). */
typedef struct RayShear {
  int kx, ky, kz;
  real Sx, Sy, Sz;
} RayShear;

SPMM_FN RayShear ray_shear_make(V3 d) {
  RayShear s;
  real ax = m_fabs(d.x), ay = m_fabs(d.y), az = m_fabs(d.z);
  int kz = (ax >= ay) ? ((ax >= az) ? 0 : 2) : ((ay >= az) ? 1 : 2);
  int kx = kz + 1;
  if (kx == 3) kx = 0;
  int ky = kx + 1;
  if (ky == 3) ky = 0;
  real dz = v3_comp(d, kz);
  if (dz < (real)0) {
    int tmp = kx;
    kx = ky;
    ky = tmp;
  }
  s.kx = kx;
  s.ky = ky;
  s.kz = kz;
#ifdef SPMM_DEVICE
  /* The three quotients as one vector division: each lane correctly rounded, so the same
   * values as three scalar divisions, in one divider instruction instead of three. */
  const float4 q = (float4)((float)v3_comp(d, kx), (float)v3_comp(d, ky), 1.0f, 0.0f) / (float)dz;
  s.Sx = (real)q.x;
  s.Sy = (real)q.y;
  s.Sz = (real)q.z;
#else
  s.Sx = v3_comp(d, kx) / dz;
  s.Sy = v3_comp(d, ky) / dz;
  s.Sz = (real)1 / dz;
#endif
  return s;
}

/* Watertight ray/triangle test (Woop et al. 2013, Listing 1, backface culling off).
 * Accepts t in the open interval (tmin, tmax). On a hit writes t and the barycentrics (u, v)
 * of B and C and returns 1. t is computed by one division and compared afterwards, so the
 * accepted set does not depend on the order triangles are tested in (needed for exact agreement
 * between BVH traversal and brute force). Zero-area triangles give det == 0 and never hit. */
/* The test on vertices already relative to the ray origin and permuted to the ray's (kx, ky, kz)
 * order: A, B, C hold (v[kx] - o[kx], v[ky] - o[ky], v[kz] - o[kz]). The BVH leaves call it with
 * coordinates loaded by index (no per-component selects); tri_intersect_wt below is the same
 * arithmetic for V3 vertices. */
/* The arithmetic of the test (Woop et al. 2013, Listing 1), written once for the one-triangle
 * test below (TYPE real) and the four-triangle test of the Wide8 leaf blocks (TYPE float4,
 * geom/bvh_wide.h): from the relative, permuted vertex coordinates it declares the sheared
 * Ax, Ay, Bx, By, Cx, Cy and the scaled barycentric coordinates (2D edge functions) U, V, W. */
#define SPMM_WT_SHEAR_EDGES(TYPE, s, Ax0, Ay0, Akz, Bx0, By0, Bkz, Cx0, Cy0, Ckz) \
  TYPE Ax = (Ax0) - (s)->Sx * (Akz);                                          \
  TYPE Ay = (Ay0) - (s)->Sy * (Akz);                                          \
  TYPE Bx = (Bx0) - (s)->Sx * (Bkz);                                          \
  TYPE By = (By0) - (s)->Sy * (Bkz);                                          \
  TYPE Cx = (Cx0) - (s)->Sx * (Ckz);                                          \
  TYPE Cy = (Cy0) - (s)->Sy * (Ckz);                                          \
  TYPE U = Cx * By - Cy * Bx;                                                 \
  TYPE V = Ax * Cy - Ay * Cx;                                                 \
  TYPE W = Bx * Ay - By * Ax
/* The scaled hit distance T (t = T / det) from the edge functions and the kz coordinates. */
#define SPMM_WT_SCALED_T(s, U, V, W, Akz, Bkz, Ckz) \
  ((U) * ((s)->Sz * (Akz)) + (V) * ((s)->Sz * (Bkz)) + (W) * ((s)->Sz * (Ckz)))

SPMM_FN int tri_intersect_wt_rel(const RayShear* s, V3 A, V3 B, V3 C, real tmin, real tmax, real* t_out,
                                 real* u_out, real* v_out) {
  SPMM_WT_SHEAR_EDGES(real, s, A.x, A.y, A.z, B.x, B.y, B.z, C.x, C.y, C.z);
#ifdef SPMM_WT_DOUBLE_FALLBACK
  /* Exactly-zero edge values: recompute in double (Section 3.3); the products of floats are
   * then exact, so the sign is correct. */
  if (U == (real)0 || V == (real)0 || W == (real)0) {
    double CxBy = (double)Cx * (double)By, CyBx = (double)Cy * (double)Bx;
    U = (real)(CxBy - CyBx);
    double AxCy = (double)Ax * (double)Cy, AyCx = (double)Ay * (double)Cx;
    V = (real)(AxCy - AyCx);
    double BxAy = (double)Bx * (double)Ay, ByAx = (double)By * (double)Ax;
    W = (real)(BxAy - ByAx);
  }
#endif
  /* Edge tests: inside when all three have the same sign (zeros allowed, which is what makes
   * edges and vertices shared by neighbours hit by at least one of them). */
  if ((U < (real)0 || V < (real)0 || W < (real)0) && (U > (real)0 || V > (real)0 || W > (real)0))
    return 0;
  real det = U + V + W;
  if (det == (real)0) return 0;
  real T = SPMM_WT_SCALED_T(s, U, V, W, A.z, B.z, C.z);
  real rcp = (real)1 / det;
  real t = T * rcp;
  if (!(t > tmin && t < tmax)) return 0; /* also rejects NaN */
  *t_out = t;
  *u_out = V * rcp;
  *v_out = W * rcp;
  return 1;
}

/* V3 a permuted to (a[kx], a[ky], a[kz]). */
SPMM_FN V3 ray_shear_permute(const RayShear* s, V3 a) {
  return v3(v3_comp(a, s->kx), v3_comp(a, s->ky), v3_comp(a, s->kz));
}

SPMM_FN int tri_intersect_wt(const RayShear* s, V3 org, V3 A0, V3 B0, V3 C0, real tmin, real tmax,
                             real* t_out, real* u_out, real* v_out) {
  /* Vertices relative to the ray origin (eq. in Section 3.2), in the ray's axis order. */
  return tri_intersect_wt_rel(s, ray_shear_permute(s, v3_sub(A0, org)), ray_shear_permute(s, v3_sub(B0, org)),
                              ray_shear_permute(s, v3_sub(C0, org)), tmin, tmax, t_out, u_out, v_out);
}

/* Robust origin for a ray spawned at surface point p (Waechter & Binder 2019, Listing 6-1):
 * move p by an integer number of ulps along the geometric normal n (256 ulps per unit of n),
 * and by a fixed float offset near the origin where ulps get too small. n must point to the
 * side the new ray leaves to (flip it by the sign of dot(n, d) before calling) and be unit
 * length. Works on the float representation the device stores, also in double host builds. */
SPMM_FN real offset_ray_comp(real p, real n) {
  const float origin = 1.0f / 32.0f;
  const float float_scale = 1.0f / 65536.0f;
  const float int_scale = 256.0f;
  float pf = (float)p;
  int of_i = (int)(int_scale * (float)n);
  int signed_of = (pf < 0.0f) ? -of_i : of_i;
  float p_i = m_as_float((uint)((int)m_as_uint(pf) + signed_of));
  return m_fabs(pf) < origin ? (real)(pf + float_scale * (float)n) : (real)p_i;
}

SPMM_FN V3 offset_ray_origin(V3 p, V3 n) {
  return v3(offset_ray_comp(p.x, n.x), offset_ray_comp(p.y, n.y), offset_ray_comp(p.z, n.z));
}

/* Per-ray data of the slab test: reciprocal direction (1/+-0 = +-inf) and, per axis, whether
 * the direction is negative (then the far plane is the box minimum). */
typedef struct RayBoxPre {
  V3 o;
  V3 inv;
  int neg_x, neg_y, neg_z;
} RayBoxPre;

SPMM_FN RayBoxPre ray_box_pre(V3 o, V3 d) {
  RayBoxPre p;
  p.o = o;
  p.inv = v3((real)1 / d.x, (real)1 / d.y, (real)1 / d.z);
  /* Sign from the reciprocal so that -0.0 picks the same planes as -inf. */
  p.neg_x = p.inv.x < (real)0;
  p.neg_y = p.inv.y < (real)0;
  p.neg_z = p.inv.z < (real)0;
  return p;
}

/* 1 + 2 ulp (of 1.0f): Ize 2013, Section 3: scaling every slab's far distance by this makes the
 * test conservative against the rounding of (b - o) * inv in float. */
#define SPMM_BOX_TFAR_SCALE ((real)1.00000024f)

/* Traversal culls boxes against tmax * (1 + 2^-20) (8 ulp) rather than tmax: the hit distance
 * the triangle test computes carries a few ulps of rounding of its own and can fall just below
 * the entry distance computed for the triangle's own box; without the margin a closer hit found
 * by brute force could be culled after an ulp-close hit on a neighbour (shared vertices). The
 * triangle test still uses the exact tmax, so the margin only costs a few extra box visits. */
#define SPMM_BOX_CULL_SCALE ((real)1.00000095f)

/* Conservative slab test of box [bmin, bmax] against the ray segment (tmin, tmax). Returns 1 and
 * the entry distance *tnear_out when the segment may overlap the box. Comparisons are ternaries
 * that ignore NaN (0 * inf when the origin lies on a slab plane of an axis-parallel ray), which
 * keeps that axis from culling: conservative, as Ize requires. */
SPMM_FN int ray_box_ize(const RayBoxPre* p, V3 bmin, V3 bmax, real tmin, real tmax,
                        real* tnear_out) {
  real tx0 = ((p->neg_x ? bmax.x : bmin.x) - p->o.x) * p->inv.x;
  real tx1 = ((p->neg_x ? bmin.x : bmax.x) - p->o.x) * p->inv.x * SPMM_BOX_TFAR_SCALE;
  real ty0 = ((p->neg_y ? bmax.y : bmin.y) - p->o.y) * p->inv.y;
  real ty1 = ((p->neg_y ? bmin.y : bmax.y) - p->o.y) * p->inv.y * SPMM_BOX_TFAR_SCALE;
  real tz0 = ((p->neg_z ? bmax.z : bmin.z) - p->o.z) * p->inv.z;
  real tz1 = ((p->neg_z ? bmin.z : bmax.z) - p->o.z) * p->inv.z * SPMM_BOX_TFAR_SCALE;
  real tn = tmin, tf = tmax;
  tn = tx0 > tn ? tx0 : tn;
  tn = ty0 > tn ? ty0 : tn;
  tn = tz0 > tn ? tz0 : tn;
  tf = tx1 < tf ? tx1 : tf;
  tf = ty1 < tf ? ty1 : tf;
  tf = tz1 < tf ? tz1 : tf;
  *tnear_out = tn;
  return tn <= tf;
}

#endif
