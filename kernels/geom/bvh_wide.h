/* Wide BVH layout (BvhLayout::Wide8) and its traversal: 8 children per node with their boxes
 * stored as SoA 8-vectors, so that one node test is a handful of float8 operations. PoCL does not
 * vectorize a traversal loop across work-items, but it maps explicit float8 to AVX registers
 * (PERFORMANCE-NOTES: "a wide BVH whose node tests are written with vector types is the way to
 * single-ray SIMD on CPU"). Included by geom/bvh.h.
 *
 * On the device f8v is OpenCL's float8; on the host a plain 8-float struct with the same size and
 * alignment and loop versions of the few operations used (the "vector emulation"). Box math is
 * in float (the node data are float) also in double host builds.
 *
 * Node: lane[k] packs a child as (index << 4) | count (bvh8_lane): count 1..15 is a leaf of
 * count triangles at slots index .. index + count - 1 of the BvhTri4 blocks; count 0 the inner
 * node index. BVH_INVALID marks an empty lane, whose box is (+inf, -inf) and never hit. Packing
 * the count keeps the node at 224 bytes (3.5 cache lines) instead of 256; indices are limited to 2^28 (the builder checks). Nodes are
 * flattened depth first, root at 0. */
#ifndef SPMMRT_GEOM_BVH_WIDE_H
#define SPMMRT_GEOM_BVH_WIDE_H

#include "intersect.h"

#ifdef SPMM_DEVICE
typedef float8 f8v;
typedef int8 i8v;
SPMM_FN f8v f8v_splat(float s) { return (f8v)(s); }
/* (a - o) * inv per lane. */
SPMM_FN f8v f8v_slab(f8v a, float o, float inv) { return (a - o) * inv; }
SPMM_FN f8v f8v_scale(f8v a, float s) { return a * s; }
/* cur := x where x > cur (NaN lanes of x leave cur: Ize's conservative rule, see intersect.h). */
SPMM_FN f8v f8v_max_keep(f8v cur, f8v x) { return select(cur, x, x > cur); }
SPMM_FN f8v f8v_min_keep(f8v cur, f8v x) { return select(cur, x, x < cur); }
SPMM_FN i8v f8v_le(f8v a, f8v b) { return a <= b; }
SPMM_FN void f8v_store(f8v a, float* p) { vstore8(a, 0, p); }
SPMM_FN void i8v_store(i8v a, int* p) { vstore8(a, 0, p); }
#else
typedef struct alignas(32) f8v { float s[8]; } f8v;
typedef struct alignas(32) i8v { int s[8]; } i8v;
static_assert(sizeof(f8v) == 32, "f8v must match OpenCL float8");
SPMM_FN f8v f8v_splat(float s) {
  f8v r;
  for (int k = 0; k < 8; ++k) r.s[k] = s;
  return r;
}
SPMM_FN f8v f8v_slab(f8v a, float o, float inv) {
  f8v r;
  for (int k = 0; k < 8; ++k) r.s[k] = (a.s[k] - o) * inv;
  return r;
}
SPMM_FN f8v f8v_scale(f8v a, float s) {
  f8v r;
  for (int k = 0; k < 8; ++k) r.s[k] = a.s[k] * s;
  return r;
}
SPMM_FN f8v f8v_max_keep(f8v cur, f8v x) {
  for (int k = 0; k < 8; ++k) cur.s[k] = x.s[k] > cur.s[k] ? x.s[k] : cur.s[k];
  return cur;
}
SPMM_FN f8v f8v_min_keep(f8v cur, f8v x) {
  for (int k = 0; k < 8; ++k) cur.s[k] = x.s[k] < cur.s[k] ? x.s[k] : cur.s[k];
  return cur;
}
SPMM_FN i8v f8v_le(f8v a, f8v b) {
  i8v r;
  for (int k = 0; k < 8; ++k) r.s[k] = a.s[k] <= b.s[k] ? -1 : 0;
  return r;
}
SPMM_FN void f8v_store(f8v a, float* p) { std::memcpy(p, a.s, sizeof(a.s)); }
SPMM_FN void i8v_store(i8v a, int* p) { std::memcpy(p, a.s, sizeof(a.s)); }
#endif

typedef struct BvhNode8 {
  f8v lox, hix, loy, hiy, loz, hiz; /* child boxes, SoA */
  uint lane[8]; /* (index << 4) | count, or BVH_INVALID */
} BvhNode8; /* 224 bytes */

#define BVH8_MAX_LEAF 15u
#define BVH8_MAX_INDEX 0x0fffffffu
SPMM_FN uint bvh8_lane(uint index, uint count) { return (index << 4) | count; }
SPMM_FN uint bvh8_lane_count(uint lane) { return lane & 15u; }
SPMM_FN uint bvh8_lane_index(uint lane) { return lane >> 4; }

/* Leaf triangles of the Wide8 layout: blocks of four in SoA form, so that a leaf test is a few
 * float4 operations on PoCL (Embree's Triangle4 blocks, here with the watertight test): p[3k + a]
 * holds axis a of vertex k of the four triangles, id their original ids. Slot s is lane s % 4 of
 * block s / 4; a leaf lane of count c covers slots index .. index + c - 1 and may start inside a
 * block, but the builder places it so that it touches no more than ceil(c / 4) blocks (and pads
 * with copies of triangles of the same block otherwise); lanes of a block outside the leaf are
 * masked. 160 bytes, 40 per triangle when full. */
typedef struct BvhTri4 {
  float4 p[9];
  uint4 id;
} BvhTri4; /* 160 bytes */

SPMM_FN float f4_lane(float4 a, int j) { return j == 0 ? a.x : (j == 1 ? a.y : (j == 2 ? a.z : a.w)); }
SPMM_FN uint u4_lane(uint4 a, int j) { return j == 0 ? a.x : (j == 1 ? a.y : (j == 2 ? a.z : a.w)); }

/* Vertex k (0, 1, 2) of lane j (0..3) of a block. */
SPMM_FN V3 bvh_tri4_vertex(const SPMM_GLOBAL BvhTri4* b, int j, int k) {
  return v3((real)f4_lane(b->p[3 * k], j), (real)f4_lane(b->p[3 * k + 1], j), (real)f4_lane(b->p[3 * k + 2], j));
}

/* Lane j of a block against the ray: the one-triangle watertight test on the same coordinates,
 * relative to the ray origin in the ray's axis order (as bvh_tri_vertex_rel of the BVH2 leaves). */
SPMM_FN int bvh_tri4_lane_test(const SPMM_GLOBAL BvhTri4* b, int j, const RayShear* sh, V3 op, real tmin, real tmax,
                               real* th, real* uh, real* vh) {
  V3 P[3];
  for (int k = 0; k < 3; ++k)
    P[k] = v3((real)f4_lane(b->p[3 * k + sh->kx], j) - op.x, (real)f4_lane(b->p[3 * k + sh->ky], j) - op.y,
              (real)f4_lane(b->p[3 * k + sh->kz], j) - op.z);
  return tri_intersect_wt_rel(sh, P[0], P[1], P[2], tmin, tmax, th, uh, vh);
}

#ifdef SPMM_DEVICE
/* All four lanes of a block at once: the arithmetic of tri_intersect_wt_rel (SPMM_WT_SHEAR_EDGES,
 * SPMM_WT_SCALED_T) in float4, lane by lane the same operations in the same order (contraction is
 * off), so the same t, u, v bit for bit. Returns the mask of lanes hit in (tmin, tmax), with their
 * t, u, v, or -1 when some edge function of a lane in [lo, hi) is exactly zero: the caller then
 * runs the one-triangle test on its lanes, whose double fallback (Woop et al., Section 3.3)
 * settles the sign (also for a triangle collapsed to a point, which always has U = V = W = 0). */
SPMM_FN int bvh_tri4_test(const SPMM_GLOBAL BvhTri4* b, int lo, int hi, const RayShear* s, V3 op, real tmin,
                          real tmax, float4* t_out, float4* u_out, float4* v_out) {
  const float4 Az = b->p[s->kz] - op.z, Bz = b->p[3 + s->kz] - op.z, Cz = b->p[6 + s->kz] - op.z;
  SPMM_WT_SHEAR_EDGES(float4, s, b->p[s->kx] - op.x, b->p[s->ky] - op.y, Az, b->p[3 + s->kx] - op.x,
                      b->p[3 + s->ky] - op.y, Bz, b->p[6 + s->kx] - op.x, b->p[6 + s->ky] - op.y, Cz);
  /* No early exit for blocks where every lane is outside: that branch is as unpredictable as the
   * hits and cost 5-15% on the bunny's and Spot's rays (same-process A/B); the division is cheaper. */
  /* Only the lanes [lo, hi) of the leaf being tested can send the block to the fallback. */
  const int4 lane = (int4)(0, 1, 2, 3);
  const int4 mine = (lane >= lo) & (lane < hi);
  if (any(((U == 0.0f) | (V == 0.0f) | (W == 0.0f)) & mine)) return -1;
  const int4 outside = ((U < 0.0f) | (V < 0.0f) | (W < 0.0f)) & ((U > 0.0f) | (V > 0.0f) | (W > 0.0f));
  const float4 det = U + V + W;
  const float4 T = SPMM_WT_SCALED_T(s, U, V, W, Az, Bz, Cz);
  const float4 rcp = 1.0f / det;
  const float4 t = T * rcp;
  const int4 ok = ~outside & (det != 0.0f) & (t > tmin) & (t < tmax);
  *t_out = t;
  *u_out = V * rcp;
  *v_out = W * rcp;
  return (ok.x ? 1 : 0) | (ok.y ? 2 : 0) | (ok.z ? 4 : 0) | (ok.w ? 8 : 0);
}
#endif

/* The lanes [lo, hi) of the block holding slot s that belong to the slot range [s, end). */
SPMM_FN int bvh_tri4_lo(uint s) { return (int)(s & 3u); }
SPMM_FN int bvh_tri4_hi(uint s, uint end) { return end - (s & ~3u) < 4u ? (int)(end - (s & ~3u)) : 4; }

/* Leaf lane (slots first .. first + count - 1) against the ray in (tmin, *tmax). Closest hit
 * (any_hit 0): a triangle replaces the current best only when strictly closer, in slot order
 * (the accept rule of every traversal); shrinks *tmax and sets *best = its slot, *bu, *bv.
 * Any hit (any_hit 1): returns 1 at the first hit. The device tests a block's four lanes at once;
 * host builds (the float and double references) run the one-triangle test on the leaf's lanes. */
SPMM_FN int bvh8_leaf(const SPMM_GLOBAL BvhTri4* blocks, uint first, uint count, const RayShear* sh, V3 o, real tmin,
                      real* tmax, uint* best, real* bu, real* bv, int any_hit) {
  const V3 op = ray_shear_permute(sh, o);
  const uint end = first + count;
  SPMM_BVH_STAT_LEAF(count);
  for (uint s = first; s < end; s = (s & ~3u) + 4u) {
    const SPMM_GLOBAL BvhTri4* b = blocks + (s >> 2);
    const int lo = bvh_tri4_lo(s), hi = bvh_tri4_hi(s, end);
#ifdef SPMM_DEVICE
    float4 t4, u4, v4;
    const int m = bvh_tri4_test(b, lo, hi, sh, op, tmin, *tmax, &t4, &u4, &v4);
    if (m == 0) continue;
#endif
    for (int j = lo; j < hi; ++j) {
      real th, uh, vh;
#ifdef SPMM_DEVICE
      if (m > 0) {
        if (!((m >> j) & 1)) continue;
        th = f4_lane(t4, j);
        if (!(th < *tmax)) continue; /* a closer lane of this block came first */
        uh = f4_lane(u4, j);
        vh = f4_lane(v4, j);
      } else
#endif
      if (!bvh_tri4_lane_test(b, j, sh, op, tmin, *tmax, &th, &uh, &vh)) continue;
      if (any_hit) return 1;
      *tmax = th;
      *bu = uh;
      *bv = vh;
      *best = (s & ~3u) + (uint)j;
    }
  }
  return 0;
}

SPMM_FN void bvh8_leaf_closest(const SPMM_GLOBAL BvhTri4* blocks, uint first, uint count, const RayShear* sh, V3 o,
                               real tmin, real* tmax, uint* best, real* bu, real* bv) {
  bvh8_leaf(blocks, first, count, sh, o, tmin, tmax, best, bu, bv, 0);
}

/* 1 when any triangle of the leaf lane is hit in (tmin, tmax). */
SPMM_FN int bvh8_leaf_any(const SPMM_GLOBAL BvhTri4* blocks, uint first, uint count, const RayShear* sh, V3 o,
                          real tmin, real tmax) {
  uint best = BVH_INVALID;
  real bu = (real)0, bv = (real)0;
  return bvh8_leaf(blocks, first, count, sh, o, tmin, &tmax, &best, &bu, &bv, 1);
}

/* Deferred subtrees: up to 7 per level; 128 entries bound depth * 7 for depth <= 18 and in
 * practice far more (only hit children are pushed). Overflow is reported, as for BVH2. */
#define BVH8_STACK_SIZE 128

/* Per-ray data of the wide box test (float, as the node data). */
typedef struct Ray8Pre {
  float ox, oy, oz, ix, iy, iz;
  int nx, ny, nz;
} Ray8Pre;

SPMM_FN Ray8Pre ray8_pre(Ray r) {
  Ray8Pre p;
  p.ox = (float)r.o.x;
  p.oy = (float)r.o.y;
  p.oz = (float)r.o.z;
  p.ix = 1.0f / (float)r.d.x;
  p.iy = 1.0f / (float)r.d.y;
  p.iz = 1.0f / (float)r.d.z;
  p.nx = p.ix < 0.0f;
  p.ny = p.iy < 0.0f;
  p.nz = p.iz < 0.0f;
  return p;
}

/* Ize's conservative slab test (intersect.h, ray_box_ize) on all 8 child boxes at once; writes
 * the entry distances and the hit mask (non-zero = hit) per lane. */
SPMM_FN void bvh8_node_test(const SPMM_GLOBAL BvhNode8* n, const Ray8Pre* p, float tmin, float tmax,
                            float* tnear, int* hit) {
  SPMM_BVH_STAT_NODE();
  f8v tn = f8v_splat(tmin), tf = f8v_splat(tmax);
  const float sc = 1.00000024f; /* SPMM_BOX_TFAR_SCALE */
  tn = f8v_max_keep(tn, f8v_slab(p->nx ? n->hix : n->lox, p->ox, p->ix));
  tf = f8v_min_keep(tf, f8v_scale(f8v_slab(p->nx ? n->lox : n->hix, p->ox, p->ix), sc));
  tn = f8v_max_keep(tn, f8v_slab(p->ny ? n->hiy : n->loy, p->oy, p->iy));
  tf = f8v_min_keep(tf, f8v_scale(f8v_slab(p->ny ? n->loy : n->hiy, p->oy, p->iy), sc));
  tn = f8v_max_keep(tn, f8v_slab(p->nz ? n->hiz : n->loz, p->oz, p->iz));
  tf = f8v_min_keep(tf, f8v_scale(f8v_slab(p->nz ? n->loz : n->hiz, p->oz, p->iz), sc));
  f8v_store(tn, tnear);
  i8v_store(f8v_le(tn, tf), hit);
}

/* Closest hit, same contract as bvh_closest (geom/bvh.h). Leaf lanes are intersected when
 * their box is hit; inner lanes are visited nearest first (insertion sort of <= 8 entries), the
 * others pushed with their entry distance and skipped on pop when beyond the closest hit. */
SPMM_FN int bvh8_closest(const SPMM_GLOBAL BvhNode8* nodes, const SPMM_GLOBAL BvhTri4* tris, Ray ray,
                         Hit* hit) {
  if (!bvh_ray_traceable(ray)) return bvh_closest_result(0, 0u, ray.tmax, (real)0, (real)0, ray.tmax, 0, hit);
  RayShear sh = ray_shear_make(ray.d);
  Ray8Pre p = ray8_pre(ray);
  real tmax = ray.tmax;
  float tcull = (float)(tmax * SPMM_BOX_CULL_SCALE);
  const float tmin = (float)ray.tmin;
  uint best = BVH_INVALID;
  real bu = (real)0, bv = (real)0;
  int flags = 0;
  uint st_node[BVH8_STACK_SIZE];
  float st_t[BVH8_STACK_SIZE];
  int sp = 0;
  uint node = 0;
  for (;;) {
    const SPMM_GLOBAL BvhNode8* n = nodes + node;
    float tn[8];
    int hm[8];
    bvh8_node_test(n, &p, tmin, tcull, tn, hm);
    uint cn[8];
    float ct[8];
    int nc = 0;
    for (int k = 0; k < 8; ++k) {
      if (!hm[k]) continue;
      uint cnt = bvh8_lane_count(n->lane[k]), ch = bvh8_lane_index(n->lane[k]);
      if (cnt > 0u) {
        bvh8_leaf_closest(tris, ch, cnt, &sh, ray.o, ray.tmin, &tmax, &best, &bu, &bv);
        tcull = (float)(tmax * SPMM_BOX_CULL_SCALE);
      } else {
        /* Insertion sort, descending t (nearest last). */
        int j = nc++;
        while (j > 0 && ct[j - 1] < tn[k]) {
          ct[j] = ct[j - 1];
          cn[j] = cn[j - 1];
          --j;
        }
        ct[j] = tn[k];
        cn[j] = ch;
      }
    }
    /* Push all but the nearest (far first), then continue with the nearest. */
    int next = -1;
    for (int j = 0; j < nc; ++j) {
      if (ct[j] > tcull) continue;
      if (j == nc - 1) {
        next = j;
      } else if (sp < BVH8_STACK_SIZE) {
        st_node[sp] = cn[j];
        st_t[sp] = ct[j];
        ++sp;
      } else {
        flags |= BVH_STACK_OVERFLOW;
      }
    }
    if (next >= 0) {
      node = cn[next];
      continue;
    }
    /* Pop the next subtree that can still hold a closer hit. */
    int found = 0;
    while (sp > 0) {
      --sp;
      if (st_t[sp] <= tcull) {
        node = st_node[sp];
        found = 1;
        break;
      }
    }
    if (!found) break;
  }
  const int found = best != BVH_INVALID;
  return bvh_closest_result(found, found ? u4_lane(tris[best >> 2].id, (int)(best & 3u)) : 0u, tmax, bu, bv, ray.tmax,
                            flags, hit);
}

/* Any hit in (tmin, tmax), same contract as bvh_occluded. No sorting: occlusion only needs some
 * hit, so inner lanes are pushed in lane order. */
SPMM_FN int bvh8_occluded(const SPMM_GLOBAL BvhNode8* nodes, const SPMM_GLOBAL BvhTri4* tris,
                          Ray ray) {
  if (!bvh_ray_traceable(ray)) return 0;
  RayShear sh = ray_shear_make(ray.d);
  Ray8Pre p = ray8_pre(ray);
  const float tcull = (float)(ray.tmax * SPMM_BOX_CULL_SCALE);
  const float tmin = (float)ray.tmin;
  int flags = 0;
  uint stack[BVH8_STACK_SIZE];
  int sp = 0;
  stack[sp++] = 0u;
  while (sp > 0) {
    const SPMM_GLOBAL BvhNode8* n = nodes + stack[--sp];
    float tn[8];
    int hm[8];
    bvh8_node_test(n, &p, tmin, tcull, tn, hm);
    for (int k = 0; k < 8; ++k) {
      if (!hm[k]) continue;
      uint cnt = bvh8_lane_count(n->lane[k]), ch = bvh8_lane_index(n->lane[k]);
      if (cnt > 0u) {
        if (bvh8_leaf_any(tris, ch, cnt, &sh, ray.o, ray.tmin, ray.tmax)) return flags | 1;
      } else if (sp < BVH8_STACK_SIZE) {
        stack[sp++] = ch;
      } else {
        flags |= BVH_STACK_OVERFLOW;
      }
    }
  }
  return flags;
}

#endif
