#include "render/scene_options.h"

#include <iostream>
#include <sstream>

#include "bvh/bvh.h"
#include "render/spmm_binding.h"

namespace spmmrt {

void parse_resolution(const std::string& s, int* w, int* h) {
  char x = 0;
  std::istringstream in(s);
  int a = 0, b = 0;
  if (!(in >> a >> x >> b) || (x != 'x' && x != 'X') || a <= 0 || b <= 0 || a > 16384 || b > 16384 || !in.eof())
    throw InputError("--res '" + s + "': expected WxH with 1 <= W, H <= 16384, e.g. 512x512");
  *w = a;
  *h = b;
}

void add_scene_options(CLI::App* cmd, SceneOptions& o) {
  cmd->add_option("scene", o.scene, "glTF 2.0 scene (.gltf/.glb); omitted: the built-in Cornell box");
  cmd->add_option("--material", o.materials, "bind an SPMM: NAME_OR_INDEX=FILE.spmm[:uv_scale] (repeatable)");
  cmd->add_flag("--plain-builtin", o.plain_builtin, "built-in scene without its SPMM materials");
  cmd->add_option("--spmm-tables", o.spmm_tables, "SPMM tables as 'buffers', 'images' or 'auto' (device policy)")
      ->check(CLI::IsMember({"auto", "buffers", "images"}))
      ->capture_default_str();
  cmd->add_flag("--hemicube", o.hemicube, "SPMM slot weights from the precomputed hemicube table");
  cmd->add_option("--pipeline", o.pipeline,
                  "mega (one kernel per frame), wavefront (one kernel per stage with queues; exact "
                  "per-stage device times in --stats) or auto (the device policy's choice)")
      ->check(CLI::IsMember({"mega", "wavefront", "auto"}));
  const BvhBuildOptions bvh_defaults;
  std::ostringstream ratio;
  ratio << bvh_defaults.merge_ratio;
  cmd->add_option("--bvh-merge-ratio", o.bvh_merge_ratio,
                  "CPU (Wide8) BVH: merge subtrees of <= " + std::to_string(bvh_defaults.merge_leaf) +
                      " triangles into one leaf where that costs at most RATIO x their SAH cost (default " +
                      ratio.str() +
                      "; 0 = no merging; larger = less memory, more triangle tests)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--res", o.res, "resolution WxH")->capture_default_str()->check([](const std::string& v) {
    int w = 0, h = 0;
    try {
      parse_resolution(v, &w, &h);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  });
  cmd->add_option("--seed", o.seed, "random seed (renders are reproducible)")->capture_default_str();
  cmd->add_option("--camera", o.camera, "glTF camera index (default: the first, else one framing the scene)");
  cmd->add_option("--device", o.device, "OpenCL device: index, 'cpu', 'gpu' or a name substring (env SPMMRT_DEVICE)");
  cmd->add_option("--kernel-dir", o.kernel_dir, "load kernel sources from DIR instead of the embedded copy");
  cmd->add_flag("--no-ao", o.no_ao, "disable ambient occlusion");
  cmd->add_option("--ao-radius", o.ao_radius, "ambient occlusion radius (default: 1/4 of the scene diagonal)");
  cmd->add_option("--ambient", o.ambient, "ambient radiance multiplying the AO term")->capture_default_str();
  cmd->add_option("--max-depth", o.max_depth, "perfect specular bounces")->capture_default_str()->check(CLI::Range(0, 64));
  cmd->add_option("--npca", o.npca, "PCA terms of the SPMM residual (default: all stored)");
  cmd->add_flag("--no-residual", o.no_residual, "do not evaluate the SPMM residual");
  cmd->add_flag("-q,--quiet", o.quiet, "no progress output");
}

RenderSettings render_settings(const SceneOptions& o) {
  RenderSettings rs;
  parse_resolution(o.res, &rs.width, &rs.height);
  rs.seed = o.seed;
  rs.ao = !o.no_ao;
  rs.ao_radius = o.ao_radius;
  rs.ambient = glm::vec3(o.ambient);
  rs.max_depth = o.max_depth;
  rs.camera = o.camera;
  rs.residual = !o.no_residual;
  rs.npca = o.npca;
  rs.spmm_images = o.spmm_tables == "auto" ? -1 : o.spmm_tables == "images" ? 1 : 0;
  rs.spmm_hemicube = o.hemicube;
  rs.pipeline = o.pipeline;
  rs.bvh_merge_ratio = o.bvh_merge_ratio;
  return rs;
}

LoadedScene load_scene(const SceneOptions& o) {
  LoadedScene l;
  l.scene = o.scene.empty() ? builtin_cornell_box() : load_gltf(o.scene);
  std::vector<SpmmBinding> bindings;
  for (const std::string& b : o.materials) bindings.push_back(parse_spmm_binding(b));
  l.spmms = bind_spmm_materials(l.scene, bindings,
                                o.scene.empty() && !o.plain_builtin ? bind_builtin_spmm(l.scene) : std::vector<spmm::Material>{});
  if (!o.quiet)
    for (const std::string& w : l.scene.warnings) std::cerr << "spmmrt: warning: " << w << "\n";
  return l;
}

std::unique_ptr<clx::Context> open_device(const SceneOptions& o) {
  auto ctx = clx::Context::create(o.device);
  ctx->set_quiet(o.quiet);
  if (!o.kernel_dir.empty()) ctx->set_kernel_dir(o.kernel_dir);
  return ctx;
}

}  // namespace spmmrt
