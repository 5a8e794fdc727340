// Kernel variants: the scene's features become a small, bounded set of -D options
// (ARCHITECTURE.md practice 6), so each kernel leaves out what the scene does not need.
// At most 2^6 feature combinations times the SPMM settings (residual on/off, N_PCA 0..8,
// images/buffers) can exist; the key names the variant in statistics and the program cache.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scene/scene.h"

namespace spmmrt {

struct Variant {
  bool punctual = false;  // point / spot / directional lights
  bool area = false;      // emissive triangles
  bool ao = false;
  bool mirror = false;
  bool textures = false;
  bool spmm = false;
  bool residual = false;  // SPMM residual evaluated
  int npca = 0;           // PCA terms compiled in (loop bound)
  bool images = false;    // SPMM tables as OpenCL images
  bool wide_bvh = false;  // 8-wide BVH nodes (CPU policy) instead of BVH2
  bool prefetch_nodes = false;  // wide_bvh: prefetch pushed children (large scenes, CPU policy)
  // The traversal kernels' items per work-item, the device policy's trace_items_per_work_item
  // (CPU 64, GPU 1): the megakernel's pixels (SPMM_PIXELS_PER_ITEM) and the wavefront
  // pipeline's rays in wf_intersect and wf_occlusion (SPMM_RAYS_PER_ITEM).
  uint32_t items_per_work_item = 1;
  uint32_t brdf_models = 0x7f;  // SPMM basis models compiled in (bit k = model id k)
  // Light-independent SPMM work (texel, cluster/function ids, PCA coefficients, view slots)
  // computed once per shading point (paper section 5.3). false recomputes it per light, the
  // paper's original data flow: a measurement switch (perf/hoist_bench), never a default.
  bool hoist = true;

  std::vector<std::string> defines() const;  // "-DHAS_AO=1" ...
  std::string key() const;                   // "pt1.ar1.ao1.mi0.tx0.sp0"
};

struct RenderSettings;
Variant derive_variant(const Scene& scene, const RenderSettings& settings);

// Every feature compiled in (the comparison kernel for the specialised variants).
Variant all_features_variant(const Variant& v);

}  // namespace spmmrt
