/* Kernel arguments for the scene buffers of pipeline.h (SceneBuffers), shared by the megakernel
 * and the wavefront kernels: SCENE_KERNEL_PARAMS declares them, SCENE_KERNEL_INIT builds the
 * SceneBuffers `s` from them. OpenCL C only. */
#ifndef SPMMRT_RENDER_SCENE_ARGS_H
#define SPMMRT_RENDER_SCENE_ARGS_H

#include "pipeline.h"

#if HAS_SPMM
#define SCENE_KERNEL_SPMM , __global const DevSpmmDesc* spmm_descs
#define SCENE_KERNEL_SPMM_INIT s.spmm_descs = spmm_descs;
#else
#define SCENE_KERNEL_SPMM
#define SCENE_KERNEL_SPMM_INIT
#endif

/* The scene buffers in SceneBuffers order (host: Renderer::set_scene_args). */
#define SCENE_KERNEL_PARAMS                                                                       \
  __global const BvhNodeT *bvh_nodes, __global const BvhTriT *bvh_tris,                       \
      __global const DevTriangle *tris, __global const DevVertex *verts,                      \
      __global const DevMaterial *materials, __global const DevTexture *textures,             \
      __global const uint *texels, __global const float *srgb_lut,                            \
      __global const DevLight *lights, __global const DevEmitterTri *emitters SCENE_KERNEL_SPMM
#define SCENE_KERNEL_INIT                                                                         \
  SceneBuffers s;                                                                             \
  s.bvh_nodes = bvh_nodes;                                                                    \
  s.bvh_tris = bvh_tris;                                                                      \
  s.tris = tris;                                                                              \
  s.verts = verts;                                                                            \
  s.materials = materials;                                                                    \
  s.textures = textures;                                                                      \
  s.texels = texels;                                                                          \
  s.srgb_lut = srgb_lut;                                                                      \
  s.lights = lights;                                                                          \
  s.emitters = emitters;                                                                      \
  SCENE_KERNEL_SPMM_INIT

#endif
