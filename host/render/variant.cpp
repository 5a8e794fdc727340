#include "render/variant.h"

#include <cstdio>

#include "render/renderer.h"

namespace spmmrt {

std::vector<std::string> Variant::defines() const {
  std::vector<std::string> d = {
      "-DHAS_PUNCTUAL=" + std::to_string(int(punctual)), "-DHAS_AREA=" + std::to_string(int(area)),
      "-DHAS_AO=" + std::to_string(int(ao)),             "-DHAS_MIRROR=" + std::to_string(int(mirror)),
      "-DHAS_TEXTURES=" + std::to_string(int(textures)), "-DHAS_SPMM=" + std::to_string(int(spmm))};
  if (wide_bvh) d.push_back("-DSPMM_BVH_WIDE8=1");
  if (wide_bvh && prefetch_nodes) d.push_back("-DSPMM_PREFETCH_NODES=1");
  if (items_per_work_item > 1) {
    d.push_back("-DSPMM_PIXELS_PER_ITEM=" + std::to_string(items_per_work_item) + "u");
    d.push_back("-DSPMM_RAYS_PER_ITEM=" + std::to_string(items_per_work_item) + "u");
  }
  if (spmm) {
    d.push_back("-DSPMM_RESIDUAL=" + std::to_string(int(residual)));
    d.push_back("-DSPMM_NPCA=" + std::to_string(residual ? npca : 0));
    d.push_back("-DSPMM_USE_IMAGES=" + std::to_string(int(images)));
    d.push_back("-DBRDF_MODEL_MASK=" + std::to_string(brdf_models) + "u");
    if (!hoist) d.push_back("-DSPMM_HOIST=0");
  }
  return d;
}

std::string Variant::key() const {
  std::string k = "pt" + std::to_string(int(punctual)) + ".ar" + std::to_string(int(area)) + ".ao" +
                  std::to_string(int(ao)) + ".mi" + std::to_string(int(mirror)) + ".tx" +
                  std::to_string(int(textures)) + ".sp" + std::to_string(int(spmm)) + (wide_bvh ? ".w8" : ".b2");
  if (items_per_work_item > 1) k += ".px" + std::to_string(items_per_work_item);
  if (spmm) {
    k += residual ? ".res" + std::to_string(npca) : ".nores";
    k += images ? ".img" : ".buf";
    char m[8];
    std::snprintf(m, sizeof(m), ".m%02x", unsigned(brdf_models & 0x7f));
    k += m;
    if (!hoist) k += ".nohoist";
  }
  if (wide_bvh && prefetch_nodes) k += ".pf";
  return k;
}

Variant derive_variant(const Scene& scene, const RenderSettings& settings) {
  Variant v;
  v.punctual = !scene.lights.empty();
  std::vector<bool> used(scene.materials.size(), false);
  for (uint32_t m : scene.tri_material)
    if (m < used.size()) used[m] = true;
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    if (!used[i]) continue;
    const Material& m = scene.materials[i];
    if (m.emission.x > 0 || m.emission.y > 0 || m.emission.z > 0) v.area = true;
    if (m.mirror) v.mirror = true;
    if (m.base_texture >= 0 && !m.mirror) v.textures = true;
    if (m.spmm >= 0) v.spmm = true;
  }
  v.ao = settings.ao;
  v.residual = v.spmm && settings.residual;
  v.hoist = settings.spmm_hoist;
  return v;
}

Variant all_features_variant(const Variant& v) {
  Variant a = v;
  a.punctual = a.area = a.ao = a.mirror = a.textures = true;
  if (a.spmm) {
    a.residual = true;
    a.npca = 8;
    a.brdf_models = 0x7f;
  }
  return a;
}

}  // namespace spmmrt
