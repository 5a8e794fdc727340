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
 * count triangles starting at index; count 0 an inner node index. BVH_INVALID marks an empty
 * lane, whose box is (+inf, -inf) and never hit. Packing the count keeps the node at 224 bytes
 * (3.5 cache lines) instead of 256; indices are limited to 2^28 (the builder checks). Nodes are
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
SPMM_FN int bvh8_closest(const SPMM_GLOBAL BvhNode8* nodes, const SPMM_GLOBAL BvhTri* tris, Ray ray,
                         Hit* hit) {
  if (!bvh_ray_traceable(ray)) return bvh_closest_result(tris, BVH_INVALID, ray.tmax, (real)0, (real)0, ray.tmax, 0, hit);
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
        bvh_leaf_closest(tris, ch, cnt, &sh, ray.o, ray.tmin, &tmax, &best, &bu, &bv);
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
  return bvh_closest_result(tris, best, tmax, bu, bv, ray.tmax, flags, hit);
}

/* Any hit in (tmin, tmax), same contract as bvh_occluded. No sorting: occlusion only needs some
 * hit, so inner lanes are pushed in lane order. */
SPMM_FN int bvh8_occluded(const SPMM_GLOBAL BvhNode8* nodes, const SPMM_GLOBAL BvhTri* tris,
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
        if (bvh_leaf_any(tris, ch, cnt, &sh, ray.o, ray.tmin, ray.tmax)) return flags | 1;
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
