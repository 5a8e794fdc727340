// Progressive renderer: turns a Scene into device buffers, builds the kernel variant the scene
// needs, renders frames (one sample per pixel each), keeps the reset rules, and reports
// statistics. Device work goes only through clx::Context::enqueue.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "bvh/bvh.h"
#include "cl/device.h"
#include "common/types.h"
#include "geom/bvh.h"
#include "image/image.h"
#include "render/variant.h"
#include "scene/scene.h"
#include "spmm/material.h"
#include "spmm/pack.h"

namespace spmmrt {

struct RenderSettings {
  int width = 512, height = 512;
  int camera = -1;          // glTF camera index; -1 = first, or framing the bounds when none
  uint32_t seed = 0;
  bool ao = true;
  float ao_radius = -1.0f;  // <= 0: 0.25 of the scene's bounding-box diagonal
  glm::vec3 ambient{0.2f};  // ambient radiance multiplying the AO plane
  int max_depth = 4;        // specular bounces
  bool residual = true;     // SPMM residual
  int npca = -1;            // PCA terms evaluated; -1 = all stored (at most 8)
  int spmm_images = -1;     // SPMM tables as images: -1 = device policy, 0 = buffers, 1 = images
  bool spmm_hemicube = false;  // slot weights from the hemicube table instead of the grid search
  bool all_features = false;   // compile every feature in (benchmark of the specialised variants)
  bool spmm_hoist = true;      // false: light-independent SPMM work per light (Variant::hoist)
  // "mega" (one kernel per frame), "wavefront" (kernels/render/wavefront.h: one kernel per
  // stage, queues in between, exact per-stage device times) or "auto" (the device policy's).
  std::string pipeline = "auto";
  int wavefront_tile = 0;      // pixels per wavefront pass; 0 = as many as the queue budget allows
  // Wide8 BVH leaf merging (BvhBuildOptions::merge_ratio); < 0 = the builder's default. Larger
  // merges more: less memory per triangle, more triangle tests per leaf.
  double bvh_merge_ratio = -1;
};

// Statistics of the frames since the last reset or stats reset (statistics JSON fields).
struct RenderStats {
  uint64_t frames = 0;
  std::vector<double> frame_ms;  // wall time per frame (enqueue to finish)
  uint64_t primary_rays = 0, shadow_rays = 0, ao_rays = 0, specular_rays = 0;
  uint64_t nonfinite = 0;
  double bvh_build_ms = 0, bvh_bytes_per_triangle = 0, bvh_sah = 0;
  size_t bvh_bytes = 0;
  double compile_ms = 0;
  bool compile_cached = false;
  std::string compile_cache_kind;
  std::string variant;
};

class Renderer {
 public:
  // `spmms` are the SPMM materials that Scene::materials[i].spmm index (bind_spmm_materials).
  Renderer(clx::Context& ctx, Scene scene, RenderSettings settings, std::vector<spmm::Material> spmms = {});

  // One frame: one sample per pixel into every accumulation plane.
  void render_frame(bool count_rays = false);
  uint32_t frames() const { return frame_; }

  // Linear RGB image of the accumulated frames (resolved on the device).
  Image resolve();

  // Reset rules (paper section 4.1): camera, geometry or light positions reset accumulation;
  // emitted radiance / intensity and ambient do not.
  void reset();
  void set_camera(const Camera& cam);          // resets
  void set_light_emission(size_t light, glm::vec3 rgb);  // no reset
  void set_ambient(glm::vec3 rgb);             // no reset
  size_t light_count() const { return lights_.size(); }
  glm::vec3 light_emission(size_t light) const;

  const Scene& scene() const { return scene_; }
  const RenderSettings& settings() const { return settings_; }
  const Variant& variant() const { return variant_; }
  bool wavefront() const { return wavefront_; }
  const char* pipeline_name() const { return wavefront_ ? "wavefront" : "mega"; }
  const RenderStats& stats() const { return stats_; }
  Camera camera() const { return camera_; }
  float ao_radius() const { return ao_radius_; }
  clx::Context& context() { return ctx_; }

  // SPMM materials (live editing): edit the returned material in place, then call
  // spmm_tables_changed(i): the tables are re-packed, only tables whose bytes changed are
  // re-uploaded, and accumulation resets. Returns the names of the re-uploaded tables.
  int spmm_count() const { return int(spmms_.size()); }
  spmm::Material* spmm_material(int i) { return i >= 0 && size_t(i) < spmms_.size() ? &spmms_[size_t(i)] : nullptr; }
  std::vector<std::string> spmm_tables_changed(int i);
  // Residual on/off and N_PCA: selects another kernel variant (cached after the first build)
  // and resets accumulation.
  void set_residual(bool on, int npca);
  const spmm::PackedSpmm& spmm_packed() const { return packed_; }

 private:
  void build_device_scene();
  BvhBuildOptions bvh_options() const;  // the BVH build of this scene and kernel variant
  void upload_camera();
  void build_program();
  DevFrame frame_params() const;  // the frame's kernel parameters (DevFrame)
  int set_scene_args(cl::Kernel& k);  // SceneBuffers arguments 0..; returns the next index
  int set_spmm_table_args(cl::Kernel& k, int a);
  spmm::PackOptions spmm_pack_options() const;
  void upload_spmm(bool only_changed, std::vector<std::string>* uploaded);
  // Wavefront pipeline (host/render/wavefront.cpp)
  void wf_build_program();
  void wf_alloc();
  void wf_render_frame(bool count_rays);

  clx::Context& ctx_;
  Scene scene_;
  RenderSettings settings_;
  Variant variant_;
  Camera camera_;
  float ao_radius_ = 1.0f, scene_scale_ = 1.0f;
  uint32_t frame_ = 0;
  uint32_t runtime_npca_ = 0;  // PCA terms evaluated (DevFrame::npca) <= the variant's bound
  uint32_t num_pixels_ = 0, num_planes_ = 0;
  std::vector<DevLight> lights_;
  DevCamera dev_camera_{};
  RenderStats stats_;

  cl::Program program_;
  cl::Kernel k_render_, k_resolve_, k_clear_;
  size_t render_local_ = 1;  // render_frame's work-group size (the policy's trace_local_size)
  std::map<std::string, cl::Buffer> buf_;
  cl::Buffer sum_, comp_, raycounts_, out_, lights_buf_;
  std::vector<spmm::Material> spmms_;
  spmm::PackedSpmm packed_;
  cl::Buffer spmm_desc_buf_;
  std::vector<cl::Memory> spmm_tables_;

  bool wavefront_ = false;
  struct Wavefront {
    cl::Program program;
    std::map<std::string, cl::Kernel> k;
    std::vector<uint32_t> models;  // basis models with a wf_basis_<id> kernel, in id order
    cl::Buffer paths[2], hits, shades, queries, spmm_shades, spmm_queries, recs, pairs, terms, counters;
    uint32_t tile = 0;             // pixels per pass (bounds the queue memory)
    uint32_t query_cap = 0, maxf = 1, pair_cap = 0;
  } wf_;

  // ---- Dynamic scenes (issue 6; viewer helper's block, kept at the end of the class) -------
  // Geometry and light motion for the interactive viewer. Every call here resets accumulation
  // (paper section 4.1: geometry and light positions change visibility); light emission stays
  // in set_light_emission, which does not.
 public:
  enum class BvhUpdateMode { Auto = 0, Refit = 1, Rebuild = 2 };
  struct BvhUpdateReport {
    bool rebuilt = false;
    double refit_ms = -1, rebuild_ms = -1;  // host time of each that ran (-1: did not run)
    double upload_ms = 0;                   // vertex, BVH and emitter uploads
    double sah_refit = 0;       // SAH cost of the refitted tree (bvh.h normalisation)
    double sah_reference = 0;   // SAH cost of the last full build (what the rule compares to)
    double sah_after = 0;       // SAH cost of the tree now on the device
    // the same without the root-area normalisation (what the Auto rule compares)
    double sah_abs_refit = 0, sah_abs_reference = 0;
    uint64_t updates = 0, rebuilds = 0;  // since construction
  };
  // Transforms the vertices of glTF node `node` (Scene::tri_node / node_names) by m, applied to
  // the node's vertices as loaded (so transforms do not accumulate), updates the BVH by the
  // rule of `mode` and re-uploads vertices, BVH and area-light emitters. Auto: refit, and
  // rebuild when the refitted SAH cost (un-normalised) exceeds (1 + tolerance) x the last
  // full build's.
  void set_node_transform(uint32_t node, const glm::mat4& m, BvhUpdateMode mode = BvhUpdateMode::Auto);
  glm::mat4 node_transform(uint32_t node) const;
  size_t dyn_node_count() const { return scene_.node_names.size(); }
  void dyn_set_bvh_tolerance(double x) { dyn_tolerance_ = x; }
  double dyn_bvh_tolerance() const { return dyn_tolerance_; }
  const BvhUpdateReport& dyn_last_bvh_update() const { return dyn_report_; }
  // Punctual light: its position. Area light: its emitter triangles (the nodes holding them)
  // are translated so that their area-weighted centroid lands on p.
  void set_light_position(size_t light, glm::vec3 p);
  glm::vec3 light_position(size_t light) const;
  bool light_is_area(size_t light) const;
  // Ambient occlusion on/off and radius (<= 0 keeps the current one); resets. The AO code must
  // be compiled in (RenderSettings::ao at construction) for `on` to have an effect.
  void dyn_set_ao(bool on, float radius = -1);
  bool dyn_ao_enabled() const { return settings_.ao; }
  // Runs the resolve kernel and returns the device buffer it wrote (width x height float4,
  // linear RGB, row 0 = top) without reading it back: the viewer's zero-copy display path
  // (host/viewer/display.h) copies it into a GL-shared image. resolve() = this + a read-back.
  const cl::Buffer& resolve_on_device();

 private:
  void dyn_init();
  void dyn_update_geometry(BvhUpdateMode mode);
  bool dyn_ready_ = false;
  double dyn_tolerance_ = 0.25;
  std::vector<glm::vec3> dyn_rest_pos_, dyn_rest_nrm_;
  std::vector<uint32_t> dyn_vertex_node_;  // node of each vertex (its first triangle's)
  std::vector<glm::mat4> dyn_node_xf_;
  std::vector<BvhNode2> dyn_nodes_;
  std::vector<BvhNode8> dyn_nodes8_;  // when the variant uses the wide layout
  std::vector<BvhTri> dyn_tris_;     // BVH2 leaf triangles
  BvhBlocks dyn_tris4_;              // Wide8 leaf blocks
  std::vector<DevEmitterTri> dyn_emitters_;  // host copy of the area-light triangles
  std::vector<int> dyn_material_light_;      // light index of each emissive material, else -1
  BvhUpdateReport dyn_report_;
};

// Statistics as JSON (for --stats FILE.json): ms per frame, Mrays/s per ray kind, device time
// per stage, BVH build time, compile time, bytes uploaded per buffer.
std::string stats_json(Renderer& r, double wall_seconds);

}  // namespace spmmrt
