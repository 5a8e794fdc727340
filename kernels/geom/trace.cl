/* Batch ray tracing: thin entry points over the traversal of bvh.h, one work-item per ray,
 * for both layouts. Used by the BVH tests on PoCL, the numerics suite and perf/embree_compare.
 * Rays: two float4 per ray (origin.xyz + tmin, dir.xyz + tmax), the ray-dump layout of perf/.
 * Hits: float4 (t, u, v, prim bits); flags: the traversal's return value (bit 0 hit,
 * BVH_STACK_OVERFLOW). */
#include "geom/bvh.h" /* kernels root: also found with -I kernels by string-built programs */

/* The two batch kernels of one layout: PREFIX##closest and PREFIX##occluded. */
#define SPMM_TRACE_KERNELS(PREFIX, NODE, TRI, CLOSEST, OCCLUDED)                                \
  __kernel void PREFIX##closest(__global const NODE* nodes, __global const TRI* tris,           \
                                __global const float4* rays, __global float4* hits,            \
                                __global uint* flags, uint n) {                                \
    uint i = get_global_id(0);                                                                 \
    if (i >= n) return;                                                                        \
    float4 a = rays[2 * i], b = rays[2 * i + 1];                                               \
    Ray r = ray_make(v3(a.x, a.y, a.z), v3(b.x, b.y, b.z), a.w, b.w);                          \
    Hit h;                                                                                     \
    int rc = CLOSEST(nodes, tris, r, &h);                                                      \
    hits[i] = (float4)(h.t, h.u, h.v, as_float(h.prim));                                       \
    flags[i] = (uint)rc;                                                                       \
  }                                                                                            \
  __kernel void PREFIX##occluded(__global const NODE* nodes, __global const TRI* tris,          \
                                 __global const float4* rays, __global uint* flags, uint n) {  \
    uint i = get_global_id(0);                                                                 \
    if (i >= n) return;                                                                        \
    float4 a = rays[2 * i], b = rays[2 * i + 1];                                               \
    Ray r = ray_make(v3(a.x, a.y, a.z), v3(b.x, b.y, b.z), a.w, b.w);                          \
    flags[i] = (uint)OCCLUDED(nodes, tris, r);                                                 \
  }

SPMM_TRACE_KERNELS(trace_, BvhNode2, BvhTri, bvh_closest, bvh_occluded)
SPMM_TRACE_KERNELS(trace8_, BvhNode8, BvhTri4, bvh8_closest, bvh8_occluded)
