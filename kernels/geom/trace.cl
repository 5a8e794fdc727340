/* Batch ray tracing: thin entry points over the traversal of bvh.h, work-items over rays,
 * for both layouts. Used by the BVH tests on PoCL, the numerics suite and perf/embree_compare.
 * Rays: two float4 per ray (origin.xyz + tmin, dir.xyz + tmax), the ray-dump layout of perf/.
 * Hits: float4 (t, u, v, prim bits); flags: the traversal's return value (bit 0 hit,
 * BVH_STACK_OVERFLOW).
 *
 * Work-item i traces rays i * SPMM_RAYS_PER_ITEM .. (i + 1) * SPMM_RAYS_PER_ITEM - 1 (the last
 * item fewer), so a launch covers ceil(n / SPMM_RAYS_PER_ITEM) items. GPUs take 1 ray per item.
 * The CPU policy (DevicePolicy::trace_items_per_work_item, trace_local_size) takes 64 per item in
 * work-groups of one: PoCL then runs no work-item loop around the traversal, and its private
 * arrays (the stack, the lane distances) are not kept as per-work-item context arrays indexed by
 * the local id. Against one ray per item in groups of 64 that raised the diffuse rays' rate by
 * 1-12% and the primary rays' by 4-13% (same-process A/B, docs/PERFORMANCE.md, session 13). */
#ifndef SPMM_RAYS_PER_ITEM
#define SPMM_RAYS_PER_ITEM 1u
#endif
#include "geom/bvh.h" /* kernels root: also found with -I kernels by string-built programs */

/* The two batch kernels of one layout: PREFIX##closest and PREFIX##occluded. */
#define SPMM_TRACE_KERNELS(PREFIX, NODE, TRI, CLOSEST, OCCLUDED)                                \
  __kernel void PREFIX##closest(__global const NODE* nodes, __global const TRI* tris,           \
                                __global const float4* rays, __global float4* hits,            \
                                __global uint* flags, uint n) {                                \
    const uint i0 = (uint)get_global_id(0) * SPMM_RAYS_PER_ITEM;                               \
    const uint end = min(i0 + SPMM_RAYS_PER_ITEM, n);                                          \
    for (uint i = i0; i < end; ++i) {                                                          \
      float4 a = rays[2 * i], b = rays[2 * i + 1];                                             \
      Ray r = ray_make(v3(a.x, a.y, a.z), v3(b.x, b.y, b.z), a.w, b.w);                        \
      Hit h;                                                                                   \
      int rc = CLOSEST(nodes, tris, r, &h);                                                    \
      hits[i] = (float4)(h.t, h.u, h.v, as_float(h.prim));                                     \
      flags[i] = (uint)rc;                                                                     \
    }                                                                                          \
  }                                                                                            \
  __kernel void PREFIX##occluded(__global const NODE* nodes, __global const TRI* tris,          \
                                 __global const float4* rays, __global uint* flags, uint n) {  \
    const uint i0 = (uint)get_global_id(0) * SPMM_RAYS_PER_ITEM;                               \
    const uint end = min(i0 + SPMM_RAYS_PER_ITEM, n);                                          \
    for (uint i = i0; i < end; ++i) {                                                          \
      float4 a = rays[2 * i], b = rays[2 * i + 1];                                             \
      Ray r = ray_make(v3(a.x, a.y, a.z), v3(b.x, b.y, b.z), a.w, b.w);                        \
      flags[i] = (uint)OCCLUDED(nodes, tris, r);                                               \
    }                                                                                          \
  }

SPMM_TRACE_KERNELS(trace_, BvhNode2, BvhTri, bvh_closest, bvh_occluded)
SPMM_TRACE_KERNELS(trace8_, BvhNode8, BvhTri4, bvh8_closest, bvh8_occluded)

/* The Wide8 traversal's lane-mask helpers (bvh_wide.h) on every mask: work-item i builds the
 * 0 / -1 lane masks whose lanes are the bits of i (8 lanes; 4 lanes from its low bits) and writes
 * their bit masks and the lowest set bit; work-item 0 also writes which path this build takes
 * (1: the x86 movmsk / tzcnt builtins, 0: the portable OR tree and clz). For the tests. */
__kernel void trace8_lane_bits(__global const uint* masks, __global uint* out, uint n) {
  uint i = get_global_id(0);
  if (i >= n) return;
  const uint m = masks[i];
  const int8 l8 = -((int8)(m) >> (int8)(0, 1, 2, 3, 4, 5, 6, 7) & (int8)(1));
  const int4 l4 = -((int4)(m) >> (int4)(0, 1, 2, 3) & (int4)(1));
  out[4 * i] = i8v_bits(l8);
  out[4 * i + 1] = i4_bits(l4);
  out[4 * i + 2] = m != 0u ? bits_lowest(m) : 32u;
#ifdef SPMM_X86_BITS
  out[4 * i + 3] = 1u;
#else
  out[4 * i + 3] = 0u;
#endif
}
