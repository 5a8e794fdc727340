#include "render/renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bvh/bvh.h"
#include "render/device_scene.h"
#include "render/launch_util.h"

namespace spmmrt {

Renderer::Renderer(clx::Context& ctx, Scene scene, RenderSettings settings, std::vector<spmm::Material> spmms)
    : ctx_(ctx), scene_(std::move(scene)), settings_(settings), spmms_(std::move(spmms)) {
  if (settings_.width <= 0 || settings_.height <= 0 || settings_.width > 16384 || settings_.height > 16384)
    throw InputError("image resolution " + std::to_string(settings_.width) + "x" +
                     std::to_string(settings_.height) + " is out of range (1..16384)");
  if (scene_.triangles.empty()) throw InputError(scene_.source + ": the scene has no triangles to render");
  scene_.compute_bounds();
  glm::vec3 ext = scene_.bounds_max - scene_.bounds_min;
  float diag = glm::length(ext);
  scene_scale_ = std::max({std::fabs(scene_.bounds_min.x), std::fabs(scene_.bounds_min.y),
                           std::fabs(scene_.bounds_min.z), std::fabs(scene_.bounds_max.x),
                           std::fabs(scene_.bounds_max.y), std::fabs(scene_.bounds_max.z), diag, 1e-6f});
  ao_radius_ = settings_.ao_radius > 0 ? settings_.ao_radius : 0.25f * std::max(diag, 1e-6f);

  if (settings_.camera >= 0) {
    if (size_t(settings_.camera) >= scene_.cameras.size())
      throw InputError(scene_.source + ": --camera " + std::to_string(settings_.camera) + " does not exist (the file has " +
                       std::to_string(scene_.cameras.size()) + " camera(s))");
    camera_ = scene_.cameras[settings_.camera];
  } else if (!scene_.cameras.empty()) {
    camera_ = scene_.cameras[0];
  } else {
    camera_ = frame_bounds(scene_);
  }

  for (const Material& m : scene_.materials)
    if (m.spmm >= int(spmms_.size()))
      throw InputError(scene_.source + ": material '" + m.name + "' refers to SPMM " + std::to_string(m.spmm) +
                       " but only " + std::to_string(spmms_.size()) + " are bound");
  variant_ = derive_variant(scene_, settings_);
  variant_.wide_bvh = ctx_.policy().bvh_layout == "wide8";
  variant_.prefetch_nodes = clx::prefetch_bvh_nodes(ctx_.policy(), scene_.triangles.size());
  // The megakernel's launch shape, fixed with its program (the policy may change afterwards).
  variant_.items_per_work_item = uint32_t(std::max<size_t>(1, ctx_.policy().trace_items_per_work_item));
  render_local_ = std::max<size_t>(1, ctx_.policy().trace_local_size);
  if (variant_.spmm) {
    uint32_t stored = 0;
    for (const spmm::Material& m : spmms_) stored = std::max(stored, m.npca);
    uint32_t want = settings_.npca < 0 ? stored : std::min<uint32_t>(uint32_t(settings_.npca), stored);
    variant_.npca = int(std::min<uint32_t>(want, 8));
    variant_.residual = settings_.residual;
    variant_.images = settings_.spmm_images < 0 ? ctx_.policy().use_images : settings_.spmm_images != 0;
    // only the basis models that occur in the bound SPMMs' dictionaries
    variant_.brdf_models = 0;
    for (const spmm::Material& m : spmms_)
      for (const spmm::Cluster& c : m.clusters)
        for (const spmm::BasisFunction& f : c.dictionary) variant_.brdf_models |= 1u << unsigned(f.model);
  }
  runtime_npca_ = uint32_t(std::max(variant_.npca, 0));
  const std::string pipe = settings_.pipeline == "auto" ? ctx_.policy().pipeline : settings_.pipeline;
  if (pipe != "mega" && pipe != "wavefront")
    throw InputError("--pipeline '" + settings_.pipeline + "' is not one of mega, wavefront, auto");
  wavefront_ = pipe == "wavefront";
  // Every feature compiled in (N_PCA bound 8); the frame's runtime values still select what is
  // evaluated, so the image equals the specialised variant's.
  if (settings_.all_features) variant_ = all_features_variant(variant_);
  num_pixels_ = uint32_t(settings_.width) * uint32_t(settings_.height);
  build_device_scene();
  build_program();
  upload_camera();
  reset();
}

void Renderer::build_program() {
  stats_.variant = variant_.key();
  clx::Context::BuildReport rep;
  program_ = ctx_.build("render/megakernel.cl", variant_.defines(), &rep);
  stats_.compile_ms = rep.ms;
  stats_.compile_cached = rep.cached;
  stats_.compile_cache_kind = rep.cache_kind;
  k_render_ = cl::Kernel(program_, "render_frame");
  k_resolve_ = cl::Kernel(program_, "resolve");
  k_clear_ = cl::Kernel(program_, "clear_planes");
  if (wavefront_) wf_build_program();
}

spmm::PackOptions Renderer::spmm_pack_options() const {
  spmm::PackOptions po;
  po.residual = variant_.residual;
  po.npca = uint32_t(variant_.npca);
  po.images = variant_.images;
  po.hemicube = settings_.spmm_hemicube;
  return po;
}

// Packs the bound SPMM materials (only what the variant needs: no residual tables when the
// residual is off, only the first N_PCA terms, only clusters that occur) and uploads them as
// buffers or images. With only_changed, tables whose bytes did not change stay on the device.
void Renderer::upload_spmm(bool only_changed, std::vector<std::string>* uploaded) {
  if (!variant_.spmm) return;
  std::vector<const spmm::Material*> mats;
  for (const spmm::Material& m : spmms_) mats.push_back(&m);
  spmm::PackedSpmm next = spmm::pack_materials(mats, spmm_pack_options());
  bool same_desc = only_changed && next.descs.size() == packed_.descs.size() &&
                   std::memcmp(next.descs.data(), packed_.descs.data(), next.descs.size() * sizeof(DevSpmmDesc)) == 0;
  if (!same_desc) {
    spmm_desc_buf_ = ctx_.upload("spmm_desc", next.descs.data(), next.descs.size() * sizeof(DevSpmmDesc));
    if (uploaded) uploaded->push_back("spmm_desc");
  }
  spmm_tables_.resize(next.tables.size());
  for (size_t i = 0; i < next.tables.size(); ++i) {
    const spmm::PackedTable& t = next.tables[i];
    if (only_changed && i < packed_.tables.size() && packed_.tables[i].blob == t.blob) continue;
    std::string name = "spmm_" + t.name;
    if (t.elements == 0) {
      // omitted table (e.g. no residual): the kernel argument still needs an object; it is
      // never read and is accounted as 0 bytes
      if (variant_.images) {
        cl::ImageFormat fmt(t.cl_channel_order, t.cl_channel_type);
        spmm_tables_[i] = cl::Image2D(ctx_.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, fmt, 1, 1, 0,
                                      const_cast<uint8_t*>(t.blob.data()));
        ctx_.upload(name, nullptr, 0);
      } else {
        spmm_tables_[i] = ctx_.upload(name, nullptr, 0);
      }
    } else if (variant_.images) {
      cl::ImageFormat fmt(t.cl_channel_order, t.cl_channel_type);
      spmm_tables_[i] = ctx_.upload_image2d(name, fmt, t.image_width, t.image_height, t.blob.data());
    } else {
      spmm_tables_[i] = ctx_.upload(name, t.blob.data(), t.blob.size());
    }
    if (uploaded) uploaded->push_back(t.name);
  }
  packed_ = std::move(next);
}

std::vector<std::string> Renderer::spmm_tables_changed(int i) {
  if (!spmm_material(i)) throw InputError("SPMM material " + std::to_string(i) + " does not exist");
  std::vector<std::string> uploaded;
  upload_spmm(true, &uploaded);
  reset();
  return uploaded;
}

void Renderer::set_residual(bool on, int npca) {
  settings_.residual = on;
  settings_.npca = npca;
  if (!variant_.spmm) return;
  uint32_t stored = 0;
  for (const spmm::Material& m : spmms_) stored = std::max(stored, m.npca);
  uint32_t want = npca < 0 ? stored : std::min<uint32_t>(uint32_t(npca), stored);
  Variant v = variant_;
  v.residual = on;
  v.npca = int(std::min<uint32_t>(want, 8));
  runtime_npca_ = uint32_t(v.npca);
  if (settings_.all_features) v = all_features_variant(v);
  if (v.key() == variant_.key()) return;  // e.g. N_PCA changed while the residual is off: same image
  variant_ = v;
  upload_spmm(false, nullptr);
  build_program();
  reset();
}

BvhBuildOptions Renderer::bvh_options() const {
  BvhBuildOptions bo;
  bo.layout = variant_.wide_bvh ? BvhLayout::Wide8 : BvhLayout::Bvh2;  // the kernels' layout
  if (settings_.bvh_merge_ratio >= 0) bo.merge_ratio = settings_.bvh_merge_ratio;
  return bo;
}

void Renderer::build_device_scene() {
  const BvhBuildOptions bo = bvh_options();
  BvhData bvh = build_bvh(scene_.positions, scene_.triangles, bo);
  stats_.bvh_build_ms = bvh.build_ms;
  stats_.bvh_bytes = bvh.bytes();
  stats_.bvh_bytes_per_triangle = bvh.bytes_per_triangle();
  stats_.bvh_sah = bvh.sah_cost;

  DeviceScene ds = pack_device_scene(scene_, variant_);
  lights_ = ds.lights;
  num_planes_ = uint32_t(lights_.size()) + 1;

  // Absent features still get a (placeholder, zero-accounted) buffer argument, never read.
  auto up = [&](const std::string& name, const void* data, size_t bytes) { return ctx_.upload(name, data, bytes); };
  if (variant_.wide_bvh)
    buf_["bvh_nodes"] = up("bvh_nodes", bvh.nodes8.data(), bvh.nodes8.size() * sizeof(bvh.nodes8[0]));
  else
    buf_["bvh_nodes"] = up("bvh_nodes", bvh.nodes.data(), bvh.nodes.size() * sizeof(bvh.nodes[0]));
  buf_["bvh_tris"] = up("bvh_tris", bvh.device_tris(), bvh.device_tris_bytes());
  buf_["triangles"] = up("triangles", ds.triangles.data(), ds.triangles.size() * sizeof(DevTriangle));
  buf_["vertices"] = up("vertices", ds.vertices.data(), ds.vertices.size() * sizeof(DevVertex));
  buf_["materials"] = up("materials", ds.materials.data(), ds.materials.size() * sizeof(DevMaterial));
  buf_["textures"] = up("textures", ds.textures.data(), ds.textures.size() * sizeof(DevTexture));
  buf_["texels"] = up("texels", ds.texels.data(), ds.texels.size() * sizeof(uint32_t));
  buf_["srgb_lut"] = up("srgb_lut", ds.srgb_lut.data(), variant_.textures ? ds.srgb_lut.size() * sizeof(float) : 0);
  buf_["emitters"] = up("emitters", ds.emitters.data(), ds.emitters.size() * sizeof(DevEmitterTri));
  // lights are re-uploaded when an emission changes (no reset), so keep them writable
  lights_buf_ = lights_.empty() ? ctx_.alloc("lights", sizeof(DevLight))
                                : ctx_.upload("lights", lights_.data(), lights_.size() * sizeof(DevLight));

  upload_spmm(false, nullptr);

  size_t plane_bytes = size_t(num_planes_) * num_pixels_ * sizeof(float4);
  sum_ = ctx_.alloc("accum_sum", plane_bytes);
  comp_ = ctx_.alloc("accum_comp", plane_bytes);
  raycounts_ = ctx_.alloc("raycounts", size_t(num_pixels_) * sizeof(uint32_t));
  out_ = ctx_.alloc("resolved", size_t(num_pixels_) * sizeof(float4));
  if (wavefront_) wf_alloc();
}

void Renderer::upload_camera() {
  dev_camera_ = make_dev_camera(camera_, settings_.width, settings_.height);
}

void Renderer::reset() {
  uint32_t count = num_planes_ * num_pixels_;
  k_clear_.setArg(0, sum_);
  k_clear_.setArg(1, comp_);
  k_clear_.setArg(2, count);
  size_t local = ctx_.policy().local_size;
  ctx_.enqueue("clear_planes", k_clear_, cl::NDRange(round_up(count, local)), cl::NDRange(local));
  frame_ = 0;
  stats_.frames = 0;
  stats_.frame_ms.clear();
  stats_.primary_rays = stats_.shadow_rays = stats_.ao_rays = stats_.specular_rays = 0;
}

void Renderer::set_camera(const Camera& cam) {
  camera_ = cam;
  upload_camera();
  reset();
}

void Renderer::set_light_emission(size_t light, glm::vec3 rgb) {
  if (light >= lights_.size()) throw InputError("light " + std::to_string(light) + " does not exist");
  lights_[light].emit = make_float4(rgb.x, rgb.y, rgb.z, 0.0f);
  ctx_.queue().enqueueWriteBuffer(lights_buf_, CL_TRUE, 0, lights_.size() * sizeof(DevLight), lights_.data());
}

glm::vec3 Renderer::light_emission(size_t light) const {
  const float4& e = lights_.at(light).emit;
  return {e.x, e.y, e.z};
}

void Renderer::set_ambient(glm::vec3 rgb) { settings_.ambient = rgb; }

DevFrame Renderer::frame_params() const {
  DevFrame fr{};
  fr.frame = frame_;
  fr.seed = settings_.seed;
  fr.width = uint32_t(settings_.width);
  fr.height = uint32_t(settings_.height);
  fr.num_lights = uint32_t(lights_.size());
  fr.num_planes = num_planes_;
  fr.max_depth = uint32_t(std::max(settings_.max_depth, 0));
  fr.flags = (settings_.ao ? FRAME_AO : 0u) | (settings_.residual ? FRAME_RESIDUAL : 0u);
  fr.ao_radius = ao_radius_;
  fr.scene_scale = scene_scale_;
  fr.npca = runtime_npca_;
  return fr;
}

// The scene buffers as kernel arguments 0.. in SceneBuffers order (kernels/render/scene_args.h);
// returns the next argument index.
int Renderer::set_scene_args(cl::Kernel& k) {
  int a = 0;
  for (const char* n : {"bvh_nodes", "bvh_tris", "triangles", "vertices", "materials", "textures", "texels", "srgb_lut"})
    k.setArg(a++, buf_[n]);
  k.setArg(a++, lights_buf_);
  k.setArg(a++, buf_["emitters"]);
  if (variant_.spmm) k.setArg(a++, spmm_desc_buf_);
  return a;
}

// The SPMM tables (SPMM_KERNEL_PARAMS order) from argument a on; returns the next index.
int Renderer::set_spmm_table_args(cl::Kernel& k, int a) {
  for (cl::Memory& t : spmm_tables_) k.setArg(a++, t);
  return a;
}

void Renderer::render_frame(bool count_rays) {
  if (wavefront_) {
    wf_render_frame(count_rays);
    return;
  }
  double t0 = now_ms();
  DevFrame fr = frame_params();

  int a = set_scene_args(k_render_);
  k_render_.setArg(a++, sizeof(DevCamera), &dev_camera_);
  int frame_arg = a;
  k_render_.setArg(a++, sizeof(DevFrame), &fr);
  k_render_.setArg(a++, sum_);
  k_render_.setArg(a++, comp_);
  k_render_.setArg(a++, ctx_.status_buffer());
  k_render_.setArg(a++, raycounts_);
  if (variant_.spmm) set_spmm_table_args(k_render_, a);

  // Launch in slices so no single enqueue runs long on display GPUs (watchdogs); the global
  // offset stays zero (PoCL compiles a new version per offset) and the slice start travels in
  // the frame parameters. A work-item renders variant_.items_per_work_item consecutive pixels, so a
  // slice is a whole number of work-groups of them.
  const size_t local = render_local_, ppi = variant_.items_per_work_item;
  const size_t slice = std::max<size_t>(local * ppi, round_up(ctx_.policy().max_pixels_per_launch, local * ppi));
  for (size_t first = 0; first < num_pixels_; first += slice) {
    fr.pixel_offset = uint32_t(first);
    k_render_.setArg(frame_arg, sizeof(DevFrame), &fr);
    const size_t n = std::min<size_t>(slice, num_pixels_ - first);
    ctx_.enqueue("render_frame", k_render_, cl::NDRange(clx::Context::items_global_size(n, ppi, local)),
                 cl::NDRange(local));
  }
  ctx_.finish();
  ++frame_;
  ++stats_.frames;
  stats_.primary_rays += num_pixels_;
  if (count_rays) {
    std::vector<uint32_t> rc(num_pixels_);
    ctx_.queue().enqueueReadBuffer(raycounts_, CL_TRUE, 0, rc.size() * sizeof(uint32_t), rc.data());
    for (uint32_t c : rc) {
      stats_.shadow_rays += c & 0xffffu;
      stats_.ao_rays += (c >> 16) & 0xffu;
      stats_.specular_rays += c >> 24;
    }
  }
  stats_.frame_ms.push_back(now_ms() - t0);
  auto st = ctx_.read_status(false);
  stats_.nonfinite = st[STATUS_NONFINITE];
}

const cl::Buffer& Renderer::resolve_on_device() {
  k_resolve_.setArg(0, sum_);
  k_resolve_.setArg(1, comp_);
  k_resolve_.setArg(2, lights_buf_);
  k_resolve_.setArg(3, uint32_t(lights_.size()));
  k_resolve_.setArg(4, num_pixels_);
  k_resolve_.setArg(5, frame_);
  float4 amb = make_float4(settings_.ambient.x, settings_.ambient.y, settings_.ambient.z, 0.0f);
  k_resolve_.setArg(6, sizeof(float4), &amb);
  k_resolve_.setArg(7, out_);
  size_t local = ctx_.policy().local_size;
  ctx_.enqueue("resolve", k_resolve_, cl::NDRange(round_up(num_pixels_, local)), cl::NDRange(local));
  return out_;
}

Image Renderer::resolve() {
  resolve_on_device();
  std::vector<float4> px(num_pixels_);
  ctx_.queue().enqueueReadBuffer(out_, CL_TRUE, 0, px.size() * sizeof(float4), px.data());
  ctx_.finish();
  Image img;
  img.width = settings_.width;
  img.height = settings_.height;
  img.channels = 3;
  img.pixels.resize(size_t(num_pixels_) * 3);
  for (size_t i = 0; i < num_pixels_; ++i) {
    img.pixels[3 * i + 0] = px[i].x;
    img.pixels[3 * i + 1] = px[i].y;
    img.pixels[3 * i + 2] = px[i].z;
  }
  return img;
}

std::string stats_json(Renderer& r, double wall_seconds) {
  const RenderStats& s = r.stats();
  nlohmann::json j;
  std::vector<double> ms = s.frame_ms;
  double median = 0, total = 0;
  for (double m : ms) total += m;
  if (!ms.empty()) {
    std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
    median = ms[ms.size() / 2];
  }
  j["frames"] = s.frames;
  j["ms_per_frame_median"] = median;
  j["ms_per_frame_mean"] = ms.empty() ? 0.0 : total / ms.size();
  j["wall_seconds"] = wall_seconds;
  j["resolution"] = {r.settings().width, r.settings().height};
  double secs = total / 1000.0;
  auto mrays = [&](uint64_t n) { return secs > 0 ? n / secs / 1e6 : 0.0; };
  j["rays"] = {{"primary", s.primary_rays}, {"shadow", s.shadow_rays}, {"ao", s.ao_rays}, {"specular", s.specular_rays}};
  uint64_t all = s.primary_rays + s.shadow_rays + s.ao_rays + s.specular_rays;
  j["mrays_per_s"] = {{"primary", mrays(s.primary_rays)}, {"shadow", mrays(s.shadow_rays)},
                      {"ao", mrays(s.ao_rays)}, {"specular", mrays(s.specular_rays)}, {"all", mrays(all)}};
  j["nonfinite_samples"] = s.nonfinite;
  j["bvh"] = {{"build_ms", s.bvh_build_ms}, {"bytes", s.bvh_bytes},
              {"bytes_per_triangle", s.bvh_bytes_per_triangle}, {"sah_cost", s.bvh_sah}};
  j["compile"] = {{"ms", s.compile_ms}, {"cached", s.compile_cached}, {"cache", s.compile_cache_kind}};
  j["variant"] = s.variant;
  j["pipeline"] = r.pipeline_name();
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& st : r.context().stage_times())
    stages[st.name] = {{"launches", st.launches}, {"total_ms", st.total_ms},
                       {"ms_per_launch", st.launches ? st.total_ms / st.launches : 0.0}};
  j["device_ms_per_stage"] = stages;
  nlohmann::json bufs = nlohmann::json::object();
  size_t total_bytes = 0;
  for (const auto& b : r.context().buffers()) {
    bufs[b.name] = b.bytes;
    total_bytes += b.bytes;
  }
  j["bytes_per_buffer"] = bufs;
  j["bytes_total"] = total_bytes;
  const auto& info = r.context().info();
  j["device"] = {{"name", info.name}, {"platform", info.platform}, {"driver", info.driver_version}};
  j["scene"] = {{"source", r.scene().source}, {"triangles", r.scene().triangles.size()},
                {"lights", r.light_count()}};
  j["seed"] = r.settings().seed;
  return j.dump(2);
}

}  // namespace spmmrt

// ---- Dynamic scenes (issue 6; viewer helper's block, kept at the end of the file) -----------
#include "render/bvh_refit.h"

namespace spmmrt {

// Host copies the dynamic calls need: the vertices as loaded (node transforms apply to them,
// so they never accumulate rounding), each vertex's node, the area-light triangles and which
// material feeds which light (pack_device_scene decides that mapping; we read it back rather
// than re-deriving it).
namespace {
double dyn_root_area(glm::vec3 lo, glm::vec3 hi) {
  glm::dvec3 e = glm::dvec3(hi) - glm::dvec3(lo);
  return 2.0 * (e.x * e.y + e.y * e.z + e.z * e.x);
}
}  // namespace

void Renderer::dyn_init() {
  if (dyn_ready_) return;
  dyn_rest_pos_ = scene_.positions;
  dyn_rest_nrm_ = scene_.normals;
  dyn_vertex_node_.assign(scene_.positions.size(), BVH_INVALID);
  if (scene_.tri_node.size() == scene_.triangles.size())
    for (size_t t = 0; t < scene_.triangles.size(); ++t)
      for (int k = 0; k < 3; ++k) {
        uint32_t v = scene_.triangles[t][k];
        if (v < dyn_vertex_node_.size() && dyn_vertex_node_[v] == BVH_INVALID) dyn_vertex_node_[v] = scene_.tri_node[t];
      }
  dyn_node_xf_.assign(scene_.node_names.size(), glm::mat4(1.0f));
  DeviceScene ds = pack_device_scene(scene_, variant_);
  dyn_emitters_ = ds.emitters;
  dyn_material_light_.assign(ds.materials.size(), -1);
  for (size_t m = 0; m < ds.materials.size(); ++m)
    if (ds.materials[m].flags & MAT_EMISSIVE) dyn_material_light_[m] = ds.materials[m].light;
  dyn_ready_ = true;
}

glm::mat4 Renderer::node_transform(uint32_t node) const {
  if (node >= dyn_node_xf_.size()) return glm::mat4(1.0f);
  return dyn_node_xf_[node];
}

void Renderer::set_node_transform(uint32_t node, const glm::mat4& m, BvhUpdateMode mode) {
  dyn_init();
  if (node >= scene_.node_names.size())
    throw InputError(scene_.source + ": node " + std::to_string(node) + " does not exist (the scene has " +
                     std::to_string(scene_.node_names.size()) + " nodes)");
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r]))
        throw InputError(scene_.source + ": transform of node '" + scene_.node_names[node] + "' is not finite");
  dyn_node_xf_[node] = m;
  // normals transform by the inverse transpose of the linear part
  glm::mat3 nm = glm::transpose(glm::inverse(glm::mat3(m)));
  for (size_t v = 0; v < dyn_vertex_node_.size(); ++v) {
    if (dyn_vertex_node_[v] != node) continue;
    scene_.positions[v] = glm::vec3(m * glm::vec4(dyn_rest_pos_[v], 1.0f));
    glm::vec3 n = nm * dyn_rest_nrm_[v];
    float len = glm::length(n);
    scene_.normals[v] = len > 0 && std::isfinite(len) ? n / len : dyn_rest_nrm_[v];
  }
  dyn_update_geometry(mode);
}

void Renderer::dyn_update_geometry(BvhUpdateMode mode) {
  BvhUpdateReport rep = dyn_report_;
  rep.refit_ms = rep.rebuild_ms = -1;
  rep.rebuilt = false;
  const bool wide = variant_.wide_bvh;
  const BvhBuildOptions bo = bvh_options();
  if (wide ? dyn_nodes8_.empty() : dyn_nodes_.empty()) {
    // first dynamic update: the tree the constructor uploaded, rebuilt from the rest positions
    // (the host copy was not kept), so this update can already be a refit
    BvhData b0 = build_bvh(dyn_rest_pos_, scene_.triangles, bo);
    dyn_nodes_ = std::move(b0.nodes);
    dyn_nodes8_ = std::move(b0.nodes8);
    dyn_tris_ = std::move(b0.tris);
    dyn_tris4_ = std::move(b0.tris4);
    rep.sah_reference = b0.sah_cost;
    rep.sah_abs_reference = b0.sah_cost * dyn_root_area(b0.bounds_min, b0.bounds_max);
  }
  bool need_build = false;
  if (!need_build && mode != BvhUpdateMode::Rebuild) {
    double t0 = now_ms();
    rep.sah_refit = wide ? bvh8_refit(dyn_nodes8_, dyn_tris4_, scene_.positions, scene_.triangles)
                         : bvh2_refit(dyn_nodes_, dyn_tris_, scene_.positions, scene_.triangles);
    rep.refit_ms = now_ms() - t0;
    rep.sah_after = rep.sah_refit;
    scene_.compute_bounds();
    rep.sah_abs_refit = rep.sah_refit * dyn_root_area(scene_.bounds_min, scene_.bounds_max);
    // The rule: a refit keeps the old partition; once its SAH cost grows past (1 + tolerance)
    // times the last full build's, traversal pays more than a rebuild costs. Compared without
    // the root-area normalisation, which would hide a stretched tree behind a grown root box.
    if (mode == BvhUpdateMode::Auto && rep.sah_abs_refit > (1.0 + dyn_tolerance_) * rep.sah_abs_reference)
      need_build = true;
  }
  if (need_build || mode == BvhUpdateMode::Rebuild) {
    BvhData b = build_bvh(scene_.positions, scene_.triangles, bo);
    rep.rebuild_ms = b.build_ms;
    dyn_nodes_ = std::move(b.nodes);
    dyn_nodes8_ = std::move(b.nodes8);
    dyn_tris_ = std::move(b.tris);
    dyn_tris4_ = std::move(b.tris4);
    rep.sah_reference = rep.sah_after = b.sah_cost;
    rep.sah_abs_reference = b.sah_cost * dyn_root_area(b.bounds_min, b.bounds_max);
    rep.rebuilt = true;
    ++rep.rebuilds;
    stats_.bvh_build_ms = b.build_ms;
  }
  ++rep.updates;
  stats_.bvh_sah = rep.sah_after;

  double t0 = now_ms();
  auto write = [&](const std::string& name, const void* data, size_t bytes) {
    cl::Buffer& b = buf_[name];
    size_t have = 0;
    if (b()) b.getInfo(CL_MEM_SIZE, &have);
    if (have == bytes && bytes > 0) {
      ctx_.queue().enqueueWriteBuffer(b, CL_TRUE, 0, bytes, data);
    } else {
      b = ctx_.upload(name, data, bytes);
    }
  };
  if (wide) {
    write("bvh_nodes", dyn_nodes8_.data(), dyn_nodes8_.size() * sizeof(BvhNode8));
    write("bvh_tris", dyn_tris4_.data(), dyn_tris4_.size() * sizeof(BvhTri4));
  } else {
    write("bvh_nodes", dyn_nodes_.data(), dyn_nodes_.size() * sizeof(BvhNode2));
    write("bvh_tris", dyn_tris_.data(), dyn_tris_.size() * sizeof(BvhTri));
  }
  DeviceScene ds = pack_device_scene(scene_, variant_);
  write("vertices", ds.vertices.data(), ds.vertices.size() * sizeof(DevVertex));
  write("emitters", ds.emitters.data(), ds.emitters.size() * sizeof(DevEmitterTri));
  dyn_emitters_ = ds.emitters;
  // area lights: new emitter ranges and areas, the (possibly edited) emission kept
  for (size_t i = 0; i < lights_.size() && i < ds.lights.size(); ++i)
    if (lights_[i].kind == LIGHT_AREA) {
      float4 e = lights_[i].emit;
      lights_[i] = ds.lights[i];
      lights_[i].emit = e;
    }
  if (!lights_.empty())
    ctx_.queue().enqueueWriteBuffer(lights_buf_, CL_TRUE, 0, lights_.size() * sizeof(DevLight), lights_.data());
  rep.upload_ms = now_ms() - t0;
  dyn_report_ = rep;
  reset();
}

bool Renderer::light_is_area(size_t light) const { return lights_.at(light).kind == LIGHT_AREA; }

glm::vec3 Renderer::light_position(size_t light) const {
  const DevLight& l = lights_.at(light);
  if (l.kind != LIGHT_AREA) return {l.pos.x, l.pos.y, l.pos.z};
  const_cast<Renderer*>(this)->dyn_init();
  // area-weighted centroid of the emitter triangles (p0 + (e1 + e2) / 3 each)
  glm::dvec3 c(0.0);
  double a = 0;
  for (uint32_t k = l.first; k < l.first + l.count && k < dyn_emitters_.size(); ++k) {
    const DevEmitterTri& e = dyn_emitters_[k];
    glm::dvec3 p0(e.p0.x, e.p0.y, e.p0.z), e1(e.e1.x, e.e1.y, e.e1.z), e2(e.e2.x, e.e2.y, e.e2.z);
    c += double(e.e2.w) * (p0 + (e1 + e2) / 3.0);
    a += e.e2.w;
  }
  return a > 0 ? glm::vec3(c / a) : glm::vec3(0.0f);
}

void Renderer::set_light_position(size_t light, glm::vec3 p) {
  if (light >= lights_.size()) throw InputError("light " + std::to_string(light) + " does not exist");
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
    throw InputError("light " + std::to_string(light) + ": position is not finite");
  DevLight& l = lights_[light];
  if (l.kind != LIGHT_AREA) {
    l.pos = make_float4(p.x, p.y, p.z, 1.0f);
    if (light < scene_.lights.size()) scene_.lights[light].position = p;
    ctx_.queue().enqueueWriteBuffer(lights_buf_, CL_TRUE, 0, lights_.size() * sizeof(DevLight), lights_.data());
    reset();
    return;
  }
  dyn_init();
  glm::vec3 delta = p - light_position(light);
  // the nodes holding this light's triangles move by delta (on top of their transforms)
  std::vector<char> moved(scene_.node_names.size(), 0);
  for (size_t t = 0; t < scene_.triangles.size() && t < scene_.tri_node.size(); ++t) {
    uint32_t mat = scene_.tri_material[t];
    if (mat < dyn_material_light_.size() && dyn_material_light_[mat] == int(light) && scene_.tri_node[t] < moved.size())
      moved[scene_.tri_node[t]] = 1;
  }
  bool any = false;
  for (size_t n = 0; n < moved.size(); ++n) {
    if (!moved[n]) continue;
    any = true;
    glm::mat4 m = dyn_node_xf_[n];
    m[3] += glm::vec4(delta, 0.0f);  // translate(delta) * m
    dyn_node_xf_[n] = m;
    glm::mat3 nm = glm::transpose(glm::inverse(glm::mat3(m)));
    for (size_t v = 0; v < dyn_vertex_node_.size(); ++v) {
      if (dyn_vertex_node_[v] != n) continue;
      scene_.positions[v] = glm::vec3(m * glm::vec4(dyn_rest_pos_[v], 1.0f));
      glm::vec3 nn = nm * dyn_rest_nrm_[v];
      float len = glm::length(nn);
      scene_.normals[v] = len > 0 && std::isfinite(len) ? nn / len : dyn_rest_nrm_[v];
    }
  }
  if (!any) throw InputError(scene_.source + ": area light " + std::to_string(light) + " has no node to move");
  dyn_update_geometry(BvhUpdateMode::Auto);
}

void Renderer::dyn_set_ao(bool on, float radius) {
  settings_.ao = on;
  if (radius > 0 && std::isfinite(radius)) ao_radius_ = radius;
  reset();
}

}  // namespace spmmrt
