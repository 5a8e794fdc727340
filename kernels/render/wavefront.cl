/* Wavefront kernels (wavefront.h has the stages and the data flow). Entry points stay thin:
 * one work-item per queue entry, `count` = the queue's length (the launch is rounded up to
 * the work-group size); the two trace stages, wf_intersect and wf_occlusion, take
 * SPMM_RAYS_PER_ITEM consecutive entries per work-item (the device policy's traversal launch
 * shape, host/cl/device.h: 64 in work-groups of one on CPUs, 1 on GPUs). */
#include "scene_args.h"
#include "wavefront.h"

#ifndef SPMM_RAYS_PER_ITEM
#define SPMM_RAYS_PER_ITEM 1u
#endif

__kernel void wf_generate(DevCamera cam, DevFrame fr, uint count, __global WfPath* paths) {
  uint i = (uint)get_global_id(0);
  if (i >= count) return;
  paths[i] = wf_stage_generate(cam, fr, fr.pixel_offset + i);
}

__kernel void wf_intersect(SCENE_KERNEL_PARAMS, uint count, __global const WfPath* paths, __global float4* hits,
                           __global uint* status) {
  const uint i0 = (uint)get_global_id(0) * SPMM_RAYS_PER_ITEM;
  const uint end = min(i0 + SPMM_RAYS_PER_ITEM, count);
  SCENE_KERNEL_INIT
  for (uint i = i0; i < end; ++i) hits[i] = wf_stage_intersect(&s, paths[i], status);
}

/* Shade: each work-item fills a WfShadeOut; the work-group then reserves queue space with one
 * global atomic per queue (local counts first) and writes its records. */
__kernel void wf_shade(SCENE_KERNEL_PARAMS, DevFrame fr, uint depth, uint count, __global const WfPath* paths,
                       __global const float4* hits, __global WfPath* next_paths, __global WfShade* shades,
                       __global WfQuery* queries, __global uint* spmm_shades, __global uint* spmm_queries,
                       __global uint* counters, __global float4* sum, __global float4* comp,
                       __global uint* status) {
  __local uint l_cnt[WFC_SPEC];
  __local uint l_base[WFC_SPEC];
  uint i = (uint)get_global_id(0);
  uint lid = (uint)get_local_id(0);
  if (lid == 0u)
    for (uint c = 0u; c < WFC_SPEC; ++c) l_cnt[c] = 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  WfShadeOut o;
  o.has_path = o.has_shade = o.is_spmm = 0;
  o.nq = 0u;
  if (i < count) {
    SCENE_KERNEL_INIT
    wf_stage_shade(&s, fr, depth, paths[i], hits[i], sum, comp, status, &o);
  }
  uint op = o.has_path ? atomic_inc(&l_cnt[WFC_PATHS]) : 0u;
  uint osh = o.has_shade ? atomic_inc(&l_cnt[WFC_SHADES]) : 0u;
  uint osp = o.is_spmm ? atomic_inc(&l_cnt[WFC_SPMM_SHADE]) : 0u;
  uint oq = o.nq ? atomic_add(&l_cnt[WFC_QUERIES], o.nq) : 0u;
  uint osq = o.is_spmm ? atomic_add(&l_cnt[WFC_SPMM_QUERY], o.nq) : 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  if (lid == 0u) {
    for (uint c = 0u; c < WFC_SPEC; ++c) l_base[c] = l_cnt[c] ? atomic_add(&counters[c], l_cnt[c]) : 0u;
    if (l_cnt[WFC_PATHS]) atomic_add(&counters[WFC_SPEC], l_cnt[WFC_PATHS]);
  }
  barrier(CLK_LOCAL_MEM_FENCE);
  WfQueues q;
  q.next_paths = next_paths;
  q.shades = shades;
  q.queries = queries;
  q.spmm_shades = spmm_shades;
  q.spmm_queries = spmm_queries;
  wf_shade_write(&o, &q, l_base[WFC_PATHS] + op, l_base[WFC_SHADES] + osh, l_base[WFC_SPMM_SHADE] + osp,
                 l_base[WFC_QUERIES] + oq, l_base[WFC_SPMM_QUERY] + osq);
}

/* Ray counts per kind are reduced in local memory first: one global atomic per work-group. */
__kernel void wf_occlusion(SCENE_KERNEL_PARAMS, uint count, __global WfQuery* queries, __global uint* counters,
                           __global uint* status) {
  __local uint n[2];
  const uint i0 = (uint)get_global_id(0) * SPMM_RAYS_PER_ITEM;
  const uint end = min(i0 + SPMM_RAYS_PER_ITEM, count);
  if (get_local_id(0) == 0) n[0] = n[1] = 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  uint c0 = 0u, c1 = 0u; /* this work-item's rays per kind */
  if (i0 < end) {
    SCENE_KERNEL_INIT
    for (uint i = i0; i < end; ++i) {
      const uint kind = wf_stage_occlusion(&s, queries, i, status);
      c0 += kind == 1u;
      c1 += kind == 2u;
    }
  }
  if (c0) atomic_add(&n[0], c0);
  if (c1) atomic_add(&n[1], c1);
  barrier(CLK_LOCAL_MEM_FENCE);
  if (get_local_id(0) == 0) {
    if (n[0]) atomic_add(&counters[WFC_SHADOW_RAYS], n[0]);
    if (n[1]) atomic_add(&counters[WFC_AO_RAYS], n[1]);
  }
}

__kernel void wf_accumulate(DevFrame fr, uint count, __global const WfQuery* queries,
                            __global const WfShade* shades, __global float4* sum, __global float4* comp,
                            __global uint* status) {
  uint i = (uint)get_global_id(0);
  if (i >= count) return;
  wf_stage_accumulate(fr, queries, shades, i, sum, comp, status);
}

#if HAS_SPMM
__kernel void wf_spmm_texel(__global const DevSpmmDesc* descs, uint count, __global const WfShade* shades,
                            __global const uint* spmm_shades, __global WfSpmmRec* recs, SPMM_KERNEL_PARAMS) {
  uint r = (uint)get_global_id(0);
  if (r >= count) return;
  SPMM_TABLES_INIT
  wf_stage_spmm_texel(descs, shades, spmm_shades, recs, r, SPMM_TABLES);
}

__kernel void wf_spmm_view(__global const DevSpmmDesc* descs, DevFrame fr, uint count, __global WfSpmmRec* recs,
                           SPMM_KERNEL_PARAMS) {
  uint r = (uint)get_global_id(0);
  if (r >= count) return;
  SPMM_TABLES_INIT
  wf_stage_spmm_view(descs, fr, recs, r, SPMM_TABLES);
}

__kernel void wf_spmm_expand(__global const DevSpmmDesc* descs, uint count, __global const WfQuery* queries,
                             __global const uint* spmm_queries, __global const WfShade* shades,
                             __global const WfSpmmRec* recs, uint maxf, uint pair_cap, __global uint* pairs,
                             __global uint* counters, __global float4* terms, SPMM_KERNEL_PARAMS) {
  uint sq = (uint)get_global_id(0);
  if (sq >= count) return;
  SPMM_TABLES_INIT
  wf_stage_spmm_expand(descs, queries, spmm_queries, shades, recs, sq, maxf, pair_cap, pairs, counters, terms,
                       SPMM_TABLES);
}

/* One kernel per basis model compiled in: wf_basis_<model id>. `pairs` points at the model's
 * queue (the host passes a sub-buffer offset by model * pair_cap). */
#define WF_BASIS_KERNEL(NAME, MODEL)                                                              \
  __kernel void NAME(__global const DevSpmmDesc* descs, uint count, __global const WfQuery* queries, \
                     __global const uint* spmm_queries, __global const WfShade* shades,              \
                     __global const WfSpmmRec* recs, __global const uint* pairs, uint pair_base,      \
                     uint maxf, __global float4* terms, SPMM_KERNEL_PARAMS) {                         \
    uint p = (uint)get_global_id(0);                                                               \
    if (p >= count) return;                                                                        \
    SPMM_TABLES_INIT                                                                               \
    wf_stage_basis(MODEL, descs, queries, spmm_queries, shades, recs, pairs + pair_base, p, maxf,   \
                   terms, SPMM_TABLES);                                                            \
  }
#if (BRDF_MODEL_MASK) & 1u
WF_BASIS_KERNEL(wf_basis_0, 0u)
#endif
#if (BRDF_MODEL_MASK) & 2u
WF_BASIS_KERNEL(wf_basis_1, 1u)
#endif
#if (BRDF_MODEL_MASK) & 4u
WF_BASIS_KERNEL(wf_basis_2, 2u)
#endif
#if (BRDF_MODEL_MASK) & 8u
WF_BASIS_KERNEL(wf_basis_3, 3u)
#endif
#if (BRDF_MODEL_MASK) & 16u
WF_BASIS_KERNEL(wf_basis_4, 4u)
#endif
#if (BRDF_MODEL_MASK) & 32u
WF_BASIS_KERNEL(wf_basis_5, 5u)
#endif
#if (BRDF_MODEL_MASK) & 64u
WF_BASIS_KERNEL(wf_basis_6, 6u)
#endif

#if SPMM_RESIDUAL
__kernel void wf_residual(__global const DevSpmmDesc* descs, DevFrame fr, uint count, __global WfQuery* queries,
                          __global const uint* spmm_queries, __global const WfShade* shades,
                          __global const WfSpmmRec* recs, SPMM_KERNEL_PARAMS) {
  uint sq = (uint)get_global_id(0);
  if (sq >= count) return;
  SPMM_TABLES_INIT
  wf_stage_residual(descs, fr, queries, spmm_queries, shades, recs, sq, SPMM_TABLES);
}
#endif

__kernel void wf_spmm_sum(__global const DevSpmmDesc* descs, DevFrame fr, uint count, __global WfQuery* queries,
                          __global const uint* spmm_queries, __global const WfShade* shades,
                          __global const WfSpmmRec* recs, __global const float4* terms, uint maxf) {
  uint sq = (uint)get_global_id(0);
  if (sq >= count) return;
  wf_stage_spmm_sum(descs, fr, queries, spmm_queries, shades, recs, terms, sq, maxf);
}
#endif
