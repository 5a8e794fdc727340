/* Device BVH layouts and their traversal, shared by the kernels and the host reference build.
 * The host builder (host/bvh/bvh.h) fills these structs; host/bvh/bvh.cpp static_asserts their
 * size and alignment (ARCHITECTURE.md, practice 3). Each layout is paired with its traversal
 * here and with CPU and PoCL checks in tests/bvh (practice 9).
 *
 * Layout BVH2 ("Aila-Laine" style node: Aila & Laine 2009, "Understanding the Efficiency of Ray
 * Traversal on GPUs"): one node holds the boxes of BOTH children, so a traversal step loads one
 * 64-byte node and tests two boxes. Nodes are flattened depth first (the left child of an inner
 * node is the next node). Per child:
 *   min.w = child index (uint bits): inner node index, or first triangle of a leaf
 *   max.w = triangle count (uint bits): 0 for an inner child, > 0 for a leaf
 * An absent child (a root with fewer than two children) has an empty box (+inf, -inf) that no
 * slab test accepts, and count 0 / index BVH_INVALID.
 * Triangles: 40 bytes each in leaf order, the nine vertex coordinates and the original triangle
 * id (no float4 padding: 8 bytes per triangle less than three float4, which the CPU's scalar
 * loads do not miss). */
#ifndef SPMMRT_GEOM_BVH_H
#define SPMMRT_GEOM_BVH_H

#include "intersect.h"

typedef struct BvhNode2 {
  float4 lmin; /* xyz left box min, w = left child index (uint bits) */
  float4 lmax; /* xyz left box max, w = left triangle count (uint bits, 0 = inner) */
  float4 rmin; /* same for the right child */
  float4 rmax;
} BvhNode2;

typedef struct BvhTri {
  float p[9]; /* vertex 0 xyz, vertex 1 xyz, vertex 2 xyz */
  uint id;    /* original triangle id */
} BvhTri;

/* Vertex k (0, 1, 2) of a triangle. */
SPMM_FN V3 bvh_tri_vertex(const SPMM_GLOBAL BvhTri* t, int k) {
  return v3((real)t->p[3 * k], (real)t->p[3 * k + 1], (real)t->p[3 * k + 2]);
}

#define BVH_INVALID 0xffffffffu
#define BVH_STACK_SIZE 64

/* Traversal statistics hooks: no-ops, except in the one host file that defines them before it
 * includes this header (host/bvh/bvh_stats.cpp: node visits, leaf lanes, triangle tests per
 * ray). SPMM_FN functions are static, so the counting copies stay in that file. */
#ifndef SPMM_BVH_STAT_NODE
#define SPMM_BVH_STAT_NODE() ((void)0)
#define SPMM_BVH_STAT_LEAF(count) ((void)0)
#endif
/* Flag in the traversal return value: the fixed stack overflowed and subtrees were skipped
 * (the builder bounds the depth so this does not happen; kernels count it in the status buffer). */
#define BVH_STACK_OVERFLOW 2

/* Vertex k of triangle q relative to the ray origin in the ray's axis order (op: the origin
 * permuted by ray_shear_permute): coordinates loaded by index instead of selected per component
 * (3-10% more rays per second on every ray kind and benchmark scene than building V3 vertices
 * for tri_intersect_wt; the same arithmetic, so the same hits bit for bit). */
SPMM_FN V3 bvh_tri_vertex_rel(const SPMM_GLOBAL BvhTri* q, int k, const RayShear* sh, V3 op) {
  return v3((real)q->p[3 * k + sh->kx] - op.x, (real)q->p[3 * k + sh->ky] - op.y, (real)q->p[3 * k + sh->kz] - op.z);
}

/* Triangle t of the leaf-ordered array against the ray. */
SPMM_FN int bvh_tri_test(const SPMM_GLOBAL BvhTri* tris, uint t, const RayShear* sh, V3 op, real tmin,
                         real tmax, real* th, real* uh, real* vh) {
  const SPMM_GLOBAL BvhTri* q = tris + t;
  return tri_intersect_wt_rel(sh, bvh_tri_vertex_rel(q, 0, sh, op), bvh_tri_vertex_rel(q, 1, sh, op),
                              bvh_tri_vertex_rel(q, 2, sh, op), tmin, tmax, th, uh, vh);
}

/* Leaf triangles first .. first + count - 1 against the ray, keeping the closest: a triangle
 * replaces the current best only when strictly closer (the accept order of every traversal).
 * Shrinks *tmax and updates *best, *bu, *bv. BVH2 leaves (Wide8 leaves: bvh8_leaf, bvh_wide.h). */
SPMM_FN void bvh_leaf_closest(const SPMM_GLOBAL BvhTri* tris, uint first, uint count, const RayShear* sh, V3 o,
                              real tmin, real* tmax, uint* best, real* bu, real* bv) {
  const V3 op = ray_shear_permute(sh, o);
  SPMM_BVH_STAT_LEAF(count);
  for (uint i = first; i < first + count; ++i) {
    real th, uh, vh;
    if (bvh_tri_test(tris, i, sh, op, tmin, *tmax, &th, &uh, &vh)) {
      *tmax = th;
      *bu = uh;
      *bv = vh;
      *best = i;
    }
  }
}

/* 1 when any leaf triangle first .. first + count - 1 is hit in (tmin, tmax). */
SPMM_FN int bvh_leaf_any(const SPMM_GLOBAL BvhTri* tris, uint first, uint count, const RayShear* sh, V3 o,
                         real tmin, real tmax) {
  const V3 op = ray_shear_permute(sh, o);
  SPMM_BVH_STAT_LEAF(count);
  for (uint i = first; i < first + count; ++i) {
    real th, uh, vh;
    if (bvh_tri_test(tris, i, sh, op, tmin, tmax, &th, &uh, &vh)) return 1;
  }
  return 0;
}

/* The closest-hit result of a traversal (both layouts): *hit and the return value; id is the
 * original id of the closest triangle when found. */
SPMM_FN int bvh_closest_result(int found, uint id, real tmax, real bu, real bv, real ray_tmax, int flags,
                               Hit* hit) {
  if (found) {
    hit->t = tmax;
    hit->u = bu;
    hit->v = bv;
    hit->prim = id;
    return flags | 1;
  }
  hit->t = ray_tmax;
  hit->u = (real)0;
  hit->v = (real)0;
  hit->prim = HIT_NONE;
  return flags;
}

/* Whether a ray can be traced: finite origin, direction and tmin (tmax may be infinite). A
 * non-finite ray turns every slab into NaN, which the conservative box test accepts, so it would
 * "hit" even the empty lanes of a wide node: the traversals report a miss for it instead. */
SPMM_FN int bvh_ray_traceable(Ray r) {
  return v3_is_finite(r.o) & v3_is_finite(r.d) & f_is_finite((float)r.tmin);
}

/* BVH2 step after a node's boxes were tested: continue with the nearer hit child, push the
 * farther one, or pop. Returns 0 when the traversal is over. */
SPMM_FN int bvh2_next(int hl, int hr, real tl, real tr, uint cl, uint cr, uint* stack, int* sp, uint* node,
                      int* flags) {
  if (hl && hr) {
    uint nearc = cl, farc = cr;
    if (tr < tl) {
      nearc = cr;
      farc = cl;
    }
    if (*sp < BVH_STACK_SIZE) stack[(*sp)++] = farc;
    else *flags |= BVH_STACK_OVERFLOW;
    *node = nearc;
  } else if (hl) {
    *node = cl;
  } else if (hr) {
    *node = cr;
  } else {
    if (*sp == 0) return 0;
    *node = stack[--(*sp)];
  }
  return 1;
}

/* Closest hit in (ray.tmin, ray.tmax). Returns (1 if hit) | (BVH_STACK_OVERFLOW if the stack
 * overflowed). On a hit, *hit holds t, u, v and the original triangle id; otherwise
 * hit->prim = HIT_NONE and hit->t = ray.tmax. Ordered traversal: the nearer child first, the
 * other pushed; leaf children are intersected as soon as their box is hit. */
SPMM_FN int bvh_closest(const SPMM_GLOBAL BvhNode2* nodes, const SPMM_GLOBAL BvhTri* tris, Ray ray,
                        Hit* hit) {
  if (!bvh_ray_traceable(ray)) return bvh_closest_result(0, 0u, ray.tmax, (real)0, (real)0, ray.tmax, 0, hit);
  RayShear sh = ray_shear_make(ray.d);
  RayBoxPre bp = ray_box_pre(ray.o, ray.d);
  real tmax = ray.tmax;
  real tcull = tmax * SPMM_BOX_CULL_SCALE;
  uint best = BVH_INVALID;
  real bu = (real)0, bv = (real)0;
  int flags = 0;
  uint stack[BVH_STACK_SIZE];
  int sp = 0;
  uint node = 0;
  for (;;) {
    BvhNode2 n = nodes[node];
    SPMM_BVH_STAT_NODE();
    real tl, tr;
    int hl = ray_box_ize(&bp, v3_from_f4(n.lmin), v3_from_f4(n.lmax), ray.tmin, tcull, &tl);
    int hr = ray_box_ize(&bp, v3_from_f4(n.rmin), v3_from_f4(n.rmax), ray.tmin, tcull, &tr);
    uint cl = m_as_uint(n.lmin.w), nl = m_as_uint(n.lmax.w);
    uint cr = m_as_uint(n.rmin.w), nr = m_as_uint(n.rmax.w);
    if (hl && nl > 0u) {
      bvh_leaf_closest(tris, cl, nl, &sh, ray.o, ray.tmin, &tmax, &best, &bu, &bv);
      tcull = tmax * SPMM_BOX_CULL_SCALE;
      hl = 0;
    }
    if (hr && nr > 0u) {
      bvh_leaf_closest(tris, cr, nr, &sh, ray.o, ray.tmin, &tmax, &best, &bu, &bv);
      tcull = tmax * SPMM_BOX_CULL_SCALE;
      hr = 0;
    }
    /* A box entered beyond the (possibly shrunk) closest hit cannot hold a closer one. */
    hl = hl && tl <= tcull;
    hr = hr && tr <= tcull;
    if (!bvh2_next(hl, hr, tl, tr, cl, cr, stack, &sp, &node, &flags)) break;
  }
  const int found = best != BVH_INVALID;
  return bvh_closest_result(found, found ? tris[best].id : 0u, tmax, bu, bv, ray.tmax, flags, hit);
}

/* Any hit in (ray.tmin, ray.tmax): returns (1 if occluded) | BVH_STACK_OVERFLOW flag. Exits at
 * the first hit found; children are visited in the same near-first order. */
SPMM_FN int bvh_occluded(const SPMM_GLOBAL BvhNode2* nodes, const SPMM_GLOBAL BvhTri* tris,
                         Ray ray) {
  if (!bvh_ray_traceable(ray)) return 0;
  RayShear sh = ray_shear_make(ray.d);
  RayBoxPre bp = ray_box_pre(ray.o, ray.d);
  real tcull = ray.tmax * SPMM_BOX_CULL_SCALE;
  int flags = 0;
  uint stack[BVH_STACK_SIZE];
  int sp = 0;
  uint node = 0;
  for (;;) {
    BvhNode2 n = nodes[node];
    SPMM_BVH_STAT_NODE();
    real tl, tr;
    int hl = ray_box_ize(&bp, v3_from_f4(n.lmin), v3_from_f4(n.lmax), ray.tmin, tcull, &tl);
    int hr = ray_box_ize(&bp, v3_from_f4(n.rmin), v3_from_f4(n.rmax), ray.tmin, tcull, &tr);
    uint cl = m_as_uint(n.lmin.w), nl = m_as_uint(n.lmax.w);
    uint cr = m_as_uint(n.rmin.w), nr = m_as_uint(n.rmax.w);
    if (hl && nl > 0u) {
      if (bvh_leaf_any(tris, cl, nl, &sh, ray.o, ray.tmin, ray.tmax)) return flags | 1;
      hl = 0;
    }
    if (hr && nr > 0u) {
      if (bvh_leaf_any(tris, cr, nr, &sh, ray.o, ray.tmin, ray.tmax)) return flags | 1;
      hr = 0;
    }
    if (!bvh2_next(hl, hr, tl, tr, cl, cr, stack, &sp, &node, &flags)) break;
  }
  return flags;
}

#include "bvh_wide.h"

/* Layout as a kernel build option (ARCHITECTURE practice 6): kernels written against BvhNodeT, BvhTriT,
 * bvh_trace_closest / bvh_trace_occluded get the wide CPU layout with -DSPMM_BVH_WIDE8 and the
 * two-box GPU layout otherwise; the host picks the matching BvhLayout for the buffers. */
#ifdef SPMM_BVH_WIDE8
typedef BvhNode8 BvhNodeT;
typedef BvhTri4 BvhTriT;
#define bvh_trace_closest bvh8_closest
#define bvh_trace_occluded bvh8_occluded
#else
typedef BvhNode2 BvhNodeT;
typedef BvhTri BvhTriT;
#define bvh_trace_closest bvh_closest
#define bvh_trace_occluded bvh_occluded
#endif

#endif
