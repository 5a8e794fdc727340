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
/* cur := x where x > cur (NaN lanes of x leave cur: Ize's conservative rule, see intersect.h). */
SPMM_FN f8v f8v_max_keep(f8v cur, f8v x) { return select(cur, x, x > cur); }
SPMM_FN f8v f8v_min_keep(f8v cur, f8v x) { return select(cur, x, x < cur); }
SPMM_FN i8v f8v_le(f8v a, f8v b) { return a <= b; }
SPMM_FN void f8v_store(f8v a, float* p) { vstore8(a, 0, p); }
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
#endif

/* The lanes of a 0 / -1 lane mask as bits (bit k = lane k), and the lowest set bit. With an x86
 * OpenCL compiler (PoCL) these are one movmsk and one tzcnt instruction; elsewhere (GPU drivers,
 * or -DSPMM_PORTABLE_BITS, which the tests build too) an OR tree and clz. */
#ifdef SPMM_DEVICE
#if !defined(SPMM_PORTABLE_BITS) && defined(__x86_64__) && defined(__AVX__) && defined(__has_builtin)
#if __has_builtin(__builtin_ia32_movmskps256) && __has_builtin(__builtin_ia32_movmskps) && __has_builtin(__builtin_ctz)
#define SPMM_X86_BITS 1
#endif
#endif
#ifdef SPMM_X86_BITS
SPMM_FN uint i8v_bits(i8v m) { return (uint)__builtin_ia32_movmskps256(as_float8(m)); }
SPMM_FN uint i4_bits(int4 m) { return (uint)__builtin_ia32_movmskps(as_float4(m)); }
#else
SPMM_FN uint i8v_bits(i8v m) {
  const int8 b = m & (int8)(1, 2, 4, 8, 16, 32, 64, 128);
  const int4 s = b.lo | b.hi;
  const int2 t = s.lo | s.hi;
  return (uint)(t.x | t.y);
}
SPMM_FN uint i4_bits(int4 m) {
  const int4 b = m & (int4)(1, 2, 4, 8);
  const int2 t = b.lo | b.hi;
  return (uint)(t.x | t.y);
}
SPMM_FN uint bits_lowest(uint m) { return 31u - clz(m & (0u - m)); }
#endif
#else
SPMM_FN uint i8v_bits(i8v m) {
  uint r = 0u;
  for (int k = 0; k < 8; ++k) r |= m.s[k] ? (1u << k) : 0u;
  return r;
}
#endif
#if !defined(SPMM_DEVICE) || defined(SPMM_X86_BITS)
SPMM_FN uint bits_lowest(uint m) { return (uint)__builtin_ctz(m); }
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
  if (i4_bits(((U == 0.0f) | (V == 0.0f) | (W == 0.0f)) & mine) != 0u) return -1;
  const int4 outside = ((U < 0.0f) | (V < 0.0f) | (W < 0.0f)) & ((U > 0.0f) | (V > 0.0f) | (W > 0.0f));
  const float4 det = U + V + W;
  const float4 T = SPMM_WT_SCALED_T(s, U, V, W, Az, Bz, Cz);
  const float4 rcp = 1.0f / det;
  const float4 t = T * rcp;
  const int4 ok = ~outside & (det != 0.0f) & (t > tmin) & (t < tmax);
  *t_out = t;
  *u_out = V * rcp;
  *v_out = W * rcp;
  return (int)i4_bits(ok & mine);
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
    if (any_hit && m > 0) return 1; /* m holds only the hit lanes of [lo, hi) */
    if (m > 0) {
      /* The hit lanes through their bit mask, read from the stored vectors: one iteration per
       * hit lane and an indexed load, where scanning [lo, hi) and extracting lane j of t4 was a
       * chain of compares and branches (the disassembly of session 14). Same lanes in the same
       * order, so the same hit; primary and diffuse rays 1-2% faster (session 15, same-process
       * A/B, docs/PERFORMANCE.md). */
      float ta[4], ua[4], va[4];
      vstore4(t4, 0, ta);
      vstore4(u4, 0, ua);
      vstore4(v4, 0, va);
      for (uint mm = (uint)m; mm != 0u; mm &= mm - 1u) {
        const uint j = bits_lowest(mm);
        const float th = ta[j];
        if (!(th < *tmax)) continue; /* a closer lane of this block came first */
        *tmax = th;
        *bu = ua[j];
        *bv = va[j];
        *best = (s & ~3u) + j;
      }
      continue;
    }
#endif
    /* Host builds, and a device block sent to the fallback (m < 0): lane by lane. */
    for (int j = lo; j < hi; ++j) {
      real th, uh, vh;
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

/* Software prefetch of a pushed child's four cache lines (Embree prefetches every child it
 * keeps, NodeRef::prefetch). Compiled in with -DSPMM_PREFETCH_NODES=1, which the CPU policy
 * passes for scenes of at least DevicePolicy::prefetch_min_triangles. For trees far larger than
 * the caches (1.0-1.1M triangles) it raised the diffuse rays' rate by 6-10%, primary 2-5%,
 * shadow about 3% and AO about 1%; for trees that fit (70k triangles and fewer) the extra
 * instructions cost about 2% (same-process A/B, docs/PERFORMANCE.md). Only clang-based
 * compilers (PoCL) have the builtin; elsewhere, and in host builds, it is a no-op. */
#ifndef SPMM_PREFETCH_NODES
#define SPMM_PREFETCH_NODES 0
#endif
SPMM_FN void bvh8_prefetch(const SPMM_GLOBAL BvhNode8* nodes, uint i) {
#if SPMM_PREFETCH_NODES && defined(SPMM_DEVICE) && defined(__has_builtin)
#if __has_builtin(__builtin_prefetch)
  const SPMM_GLOBAL char* q = (const SPMM_GLOBAL char*)(nodes + i);
  __builtin_prefetch(q);
  __builtin_prefetch(q + 64);
  __builtin_prefetch(q + 128);
  __builtin_prefetch(q + 192); /* a node is 224 bytes: four lines at any 32-byte alignment */
#endif
#else
  (void)nodes;
  (void)i;
#endif
}

/* Per-ray data of the wide box test (float, as the node data). */
typedef struct Ray8Pre {
  float ox, oy, oz, ix, iy, iz;
  float fx, fy, fz; /* ix, iy, iz times SPMM_BOX_TFAR_SCALE: the far planes' factors */
  int nx, ny, nz;
} Ray8Pre;

SPMM_FN Ray8Pre ray8_pre(Ray r) {
  Ray8Pre p;
  p.ox = (float)r.o.x;
  p.oy = (float)r.o.y;
  p.oz = (float)r.o.z;
#ifdef SPMM_DEVICE
  /* One vector division, as in ray_shear_make: the same correctly rounded quotients as three
   * scalar ones. Together the two took a ray's set-up from six divisions to two; primary rays
   * 1-5% and shadow rays 0-7% faster, AO and diffuse 0-2% (session 17, same-process A/B,
   * docs/PERFORMANCE.md). */
  const float4 inv = 1.0f / (float4)((float)r.d.x, (float)r.d.y, (float)r.d.z, 1.0f);
  p.ix = inv.x;
  p.iy = inv.y;
  p.iz = inv.z;
#else
  p.ix = 1.0f / (float)r.d.x;
  p.iy = 1.0f / (float)r.d.y;
  p.iz = 1.0f / (float)r.d.z;
#endif
  /* Ize's scale folded into the reciprocal once per ray: (b - o) * (inv * s) has as many
   * roundings as ((b - o) * inv) * s, so the same bound, and saves three products per node.
   * (A product of two floats is exact in double, so this is a float product in every build.) */
  p.fx = (float)(p.ix * SPMM_BOX_TFAR_SCALE);
  p.fy = (float)(p.iy * SPMM_BOX_TFAR_SCALE);
  p.fz = (float)(p.iz * SPMM_BOX_TFAR_SCALE);
  p.nx = p.ix < 0.0f;
  p.ny = p.iy < 0.0f;
  p.nz = p.iz < 0.0f;
  return p;
}

/* Ize's conservative slab test (intersect.h, ray_box_ize) on all 8 child boxes at once: the
 * entry distances in *tnear and the hit lanes as bits (bit k = lane k). */
SPMM_FN uint bvh8_node_hits(const SPMM_GLOBAL BvhNode8* n, const Ray8Pre* p, float tmin, float tmax, f8v* tnear) {
  SPMM_BVH_STAT_NODE();
  f8v tn = f8v_splat(tmin), tf = f8v_splat(tmax);
  tn = f8v_max_keep(tn, f8v_slab(p->nx ? n->hix : n->lox, p->ox, p->ix));
  tf = f8v_min_keep(tf, f8v_slab(p->nx ? n->lox : n->hix, p->ox, p->fx));
  tn = f8v_max_keep(tn, f8v_slab(p->ny ? n->hiy : n->loy, p->oy, p->iy));
  tf = f8v_min_keep(tf, f8v_slab(p->ny ? n->loy : n->hiy, p->oy, p->fy));
  tn = f8v_max_keep(tn, f8v_slab(p->nz ? n->hiz : n->loz, p->oz, p->iz));
  tf = f8v_min_keep(tf, f8v_slab(p->nz ? n->loz : n->hiz, p->oz, p->fz));
  *tnear = tn;
  return i8v_bits(f8v_le(tn, tf));
}

/* Closest hit, same contract as bvh_closest (geom/bvh.h). The hit lanes of a node are visited
 * through its bit mask in lane order (Embree's mask-and-bit-scan loop: one branch per hit lane,
 * not one per lane). Leaf lanes are intersected at once; of the inner lanes the nearest (by entry
 * distance; the later lane on ties) is visited next and the others are pushed with their entry
 * distance, skipped on pop when beyond the closest hit. */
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
    f8v tnv;
    uint m = bvh8_node_hits(n, &p, tmin, tcull, &tnv);
    f8v_store(tnv, tn);
    uint near_node = BVH_INVALID;
    float near_t = 0.0f;
    while (m != 0u) {
      const uint k = bits_lowest(m);
      m &= m - 1u;
      const uint w = n->lane[k];
      const uint cnt = bvh8_lane_count(w), ch = bvh8_lane_index(w);
      if (cnt > 0u) {
        bvh8_leaf_closest(tris, ch, cnt, &sh, ray.o, ray.tmin, &tmax, &best, &bu, &bv);
        tcull = (float)(tmax * SPMM_BOX_CULL_SCALE);
        continue;
      }
      if (near_node == BVH_INVALID) {
        near_node = ch;
        near_t = tn[k];
        continue;
      }
      /* Push the farther of this lane and the nearest so far, with selects rather than a
       * branch: the comparison is as unpredictable as the ray, and the branch-free form made
       * primary rays 3-7% faster (13 of 14 runs) and diffuse rays 0-11% (session 10, same-process
       * A/B, docs/PERFORMANCE.md). */
      const float tk = tn[k];
      const int closer = tk <= near_t;
      const uint push_node = closer ? near_node : ch;
      const float push_t = closer ? near_t : tk;
      near_node = closer ? ch : near_node;
      near_t = closer ? tk : near_t;
      bvh8_prefetch(nodes, push_node);
      if (sp < BVH8_STACK_SIZE) {
        st_node[sp] = push_node;
        st_t[sp] = push_t;
        ++sp;
      } else {
        flags |= BVH_STACK_OVERFLOW;
      }
    }
    if (near_node != BVH_INVALID && near_t <= tcull) {
      node = near_node;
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
 * hit, so the hit lanes are taken in lane order (leaves tested at once, inner lanes pushed), as
 * Embree does. The last hit inner lane, which would be popped first, is visited next without
 * the push and pop (the same order of nodes; shadow and AO rays about 4% faster, session 15,
 * same-process A/B, docs/PERFORMANCE.md). (Visiting the nearest inner lane first, as
 * bvh8_closest does, was 2-8% faster on the sphere's and Spot's shadow rays but 8-40% slower on
 * the Cornell box's, whose occluders are far walls, and no faster on AO rays.) Pushed children
 * are prefetched as in bvh8_closest (large scenes: shadow and AO rays 1-4% faster). */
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
  uint node = 0u;
  for (;;) {
    const SPMM_GLOBAL BvhNode8* n = nodes + node;
    f8v tn;
    uint m = bvh8_node_hits(n, &p, tmin, tcull, &tn);
    uint next = BVH_INVALID; /* the last hit inner lane: visited next, not pushed */
    while (m != 0u) {
      const uint k = bits_lowest(m);
      m &= m - 1u;
      const uint w = n->lane[k];
      const uint cnt = bvh8_lane_count(w), ch = bvh8_lane_index(w);
      if (cnt > 0u) {
        if (bvh8_leaf_any(tris, ch, cnt, &sh, ray.o, ray.tmin, ray.tmax)) return flags | 1;
        continue;
      }
      if (next != BVH_INVALID) {
        bvh8_prefetch(nodes, next);
        if (sp < BVH8_STACK_SIZE) {
          stack[sp++] = next;
        } else {
          flags |= BVH_STACK_OVERFLOW;
        }
      }
      next = ch;
    }
    if (next != BVH_INVALID) {
      node = next;
      continue;
    }
    if (sp == 0) break;
    node = stack[--sp];
  }
  return flags;
}

#endif
