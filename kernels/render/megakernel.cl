/* Megakernel: each work-item runs every stage of pipeline.h for one frame on SPMM_PIXELS_PER_ITEM
 * consecutive pixels (1 on GPUs; the CPU policy's DevicePolicy::trace_items_per_work_item, in
 * work-groups of one: see host/cl/device.h). Entry points stay thin: they fetch ids, gather
 * buffers and call the stage functions. */
#include "scene_args.h"

#ifndef SPMM_PIXELS_PER_ITEM
#define SPMM_PIXELS_PER_ITEM 1u
#endif

__kernel void render_frame(SCENE_KERNEL_PARAMS, DevCamera cam, DevFrame fr, __global float4* sum,
                           __global float4* comp, __global uint* status, __global uint* raycounts
#if HAS_SPMM
                           , SPMM_KERNEL_PARAMS
#endif
) {
#if HAS_SPMM
  SPMM_TABLES_INIT
#endif
  const uint p0 = (uint)get_global_id(0) * SPMM_PIXELS_PER_ITEM + fr.pixel_offset;
  const uint end = min(p0 + SPMM_PIXELS_PER_ITEM, fr.width * fr.height);
  SCENE_KERNEL_INIT
  for (uint pixel = p0; pixel < end; ++pixel)
    raycounts[pixel] = render_pixel(&s, cam, fr, pixel, sum, comp, status
#if HAS_SPMM
                                    , SPMM_TABLES
#endif
    );
}

__kernel void resolve(__global const float4* sum, __global const float4* comp,
                      __global const DevLight* lights, uint num_lights, uint num_pixels, uint frames,
                      float4 ambient, __global float4* out) {
  uint pixel = (uint)get_global_id(0);
  if (pixel >= num_pixels) return;
  out[pixel] = resolve_pixel(sum, comp, lights, num_lights, num_pixels, pixel, frames, ambient);
}

__kernel void clear_planes(__global float4* sum, __global float4* comp, uint count) {
  uint i = (uint)get_global_id(0);
  if (i >= count) return;
  sum[i] = (float4)(0.0f);
  comp[i] = (float4)(0.0f);
}
