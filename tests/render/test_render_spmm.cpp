// SPMM materials in the renderer, on PoCL: a one-term Lambertian SPMM against the closed form,
// buffers vs images, host double reference vs device, residual/N_PCA variants, uploads that
// leave out what the render does not need, and binding through the glTF extension.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>

#include "analytic_scenes.h"
#include "common/pocl_context.h"
#include "cl/device.h"
#include "render/reference.h"
#include "render/renderer.h"
#include "render/spmm_binding.h"
#include "spmm/format.h"

using namespace spmmrt;
using namespace spmmrt::testing;

namespace {

clx::Context& ctx() { return pocl_context(); }

// An SPMM whose every texel is one Lambertian basis with weight rho (no residual content).
spmm::Material lambert_spmm(float rho, uint32_t npca = 0) {
  spmm::Material m;
  m.name = "lambert";
  m.width = m.height = 2;
  m.slots = spmm::bonn_slots();
  m.npca = npca;
  m.max_functions = 1;
  m.rgb_weights = true;
  spmm::Cluster c;
  spmm::BasisFunction f;
  f.model = spmm::Model::Lambert;
  c.dictionary.push_back(f);
  size_t s2 = m.slots.size() * m.slots.size() * 3;
  c.residual_mean.assign(s2, 0.0f);
  for (uint32_t i = 0; i < npca; ++i) c.residual_basis.push_back(std::vector<float>(s2, 0.0f));
  m.clusters.push_back(c);
  m.cluster_id.assign(4, 0);
  m.num_functions.assign(4, 1);
  m.function_index.assign(4, 0);
  m.weights.assign(12, rho);
  m.pca_coef.assign(4 * npca, 0.0f);
  return m;
}

double max_abs_diff(const Image& a, const Image& b) {
  double m = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) m = std::max(m, double(std::fabs(a.pixels[i] - b.pixels[i])));
  return m;
}

Image render(const Scene& s, RenderSettings rs, std::vector<spmm::Material> spmms, int frames) {
  Renderer r(ctx(), s, rs, std::move(spmms));
  for (int f = 0; f < frames; ++f) r.render_frame();
  return r.resolve();
}

RenderSettings small() {
  RenderSettings rs;
  rs.width = rs.height = 32;
  rs.seed = 5;
  return rs;
}

}  // namespace

TEST(RenderSpmm, OneTermLambertSpmmMatchesTheInverseSquareCosineLaw) {
  const float rho = 0.6f, I = 8.0f, h = 1.0f;
  const double fov = 1.0471975511965976;
  const glm::dvec3 L(-0.2, 1.5, 0.3);
  Scene s;
  s.source = "<spmm plane>";
  int m = add_material(s, "cloth", glm::vec3(0.1f));
  s.materials[m].spmm = 0;
  s.materials[m].spmm_uv_scale = 3.0f;
  add_floor(s, 100.0f, m);
  PunctualLight pl;
  pl.position = glm::vec3(L);
  pl.intensity = I;
  s.lights.push_back(pl);
  s.cameras.push_back(down_camera(h, float(fov)));
  RenderSettings rs = small();
  rs.width = rs.height = 48;
  rs.ao = false;
  Image img = render(s, rs, {lambert_spmm(rho)}, 32);
  double max_rel = 0;
  for (int y = 0; y < rs.height; ++y)
    for (int x = 0; x < rs.width; ++x) {
      double e = 0;
      const int n = 8;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          glm::dvec3 p = floor_point((x + (i + 0.5) / n) / rs.width, (y + (j + 0.5) / n) / rs.height, h, fov);
          glm::dvec3 d = L - p;
          double d2 = glm::dot(d, d);
          e += rho / M_PI * I * (d.y / std::sqrt(d2)) / d2;
        }
      e /= n * n;
      max_rel = std::max(max_rel, std::fabs(img.at(x, y, 1) - e) / e);
    }
  EXPECT_LT(max_rel, 5e-3);
}

TEST(RenderSpmm, BuffersAndImagesGiveTheSameImage) {
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  ASSERT_EQ(spmms.size(), 2u);
  RenderSettings rs = small();
  rs.spmm_images = 0;
  Image a = render(s, rs, spmms, 3);
  rs.spmm_images = 1;
  Renderer rb(ctx(), s, rs, spmms);
  EXPECT_TRUE(rb.variant().images);
  for (int f = 0; f < 3; ++f) rb.render_frame();
  Image b = rb.resolve();
  EXPECT_LT(max_abs_diff(a, b), 1e-6);
}

TEST(RenderSpmm, HostDoubleReferenceAgreesWithDeviceOnSpmmScene) {
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  RenderSettings rs = small();
  Image dev = render(s, rs, spmms, 4);
  Image ref = render_reference(s, rs, 4, nullptr, spmms);
  size_t close = 0;
  double sum_abs = 0, sum_ref = 0;
  for (size_t i = 0; i < dev.pixels.size(); ++i) {
    double d = std::fabs(double(dev.pixels[i]) - ref.pixels[i]);
    sum_abs += d;
    sum_ref += std::fabs(ref.pixels[i]);
    if (d <= 1e-4 + 1e-3 * std::fabs(ref.pixels[i])) ++close;
  }
  std::printf("SPMM scene, host double vs PoCL float: %.3f%% within 1e-3, mean |diff|/mean %.3g\n",
              100.0 * close / dev.pixels.size(), sum_abs / sum_ref);
  EXPECT_GT(double(close) / dev.pixels.size(), 0.99);
  EXPECT_LT(sum_abs / sum_ref, 2e-3);
}

TEST(RenderSpmm, ResidualAndNpcaChangeOnlySpmmPixels) {
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  Scene plain = builtin_cornell_box();
  RenderSettings rs = small();
  Image base = render(plain, rs, {}, 2);
  Image full = render(s, rs, spmms, 2);
  std::vector<bool> on_spmm(size_t(rs.width) * rs.height);
  for (size_t p = 0; p < on_spmm.size(); ++p)
    for (int c = 0; c < 3; ++c) on_spmm[p] = on_spmm[p] || base.pixels[3 * p + c] != full.pixels[3 * p + c];
  size_t spmm_pixels = std::count(on_spmm.begin(), on_spmm.end(), true);
  EXPECT_GT(spmm_pixels, on_spmm.size() / 20);  // the boxes cover a good part of the image
  for (int variant = 0; variant < 6; ++variant) {
    RenderSettings v = rs;
    if (variant == 5) v.residual = false;
    else v.npca = variant;  // 0..4
    Renderer r(ctx(), s, v, spmms);
    r.render_frame();
    r.render_frame();
    Image img = r.resolve();
    size_t changed = 0;
    for (size_t p = 0; p < on_spmm.size(); ++p) {
      bool diff = false;
      for (int c = 0; c < 3; ++c) diff = diff || img.pixels[3 * p + c] != full.pixels[3 * p + c];
      if (diff) {
        ++changed;
        EXPECT_TRUE(on_spmm[p]) << "pixel " << p << " changed off the SPMM surfaces, variant " << r.variant().key();
      }
      for (int c = 0; c < 3; ++c) ASSERT_TRUE(std::isfinite(img.pixels[3 * p + c]));
    }
    if (variant < 4) {
      EXPECT_GT(changed, 0u) << r.variant().key();  // fewer PCA terms: a different image
    }
  }
}

TEST(RenderSpmm, UploadsLeaveOutWhatTheRenderDoesNotNeed) {
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  auto bytes_of = [&](const RenderSettings& rs, const std::string& name) {
    auto c = clx::Context::create("cpu");  // fresh accounting
    c->set_quiet(true);
    Renderer r(*c, s, rs, spmms);
    for (const auto& b : c->buffers())
      if (b.name == name) return b.bytes;
    return size_t(0);
  };
  RenderSettings rs = small();
  size_t res4 = bytes_of(rs, "spmm_residual");
  rs.npca = 2;
  size_t res2 = bytes_of(rs, "spmm_residual");
  size_t coef2 = bytes_of(rs, "spmm_coef");
  rs.residual = false;
  size_t res_off = bytes_of(rs, "spmm_residual"), coef_off = bytes_of(rs, "spmm_coef");
  EXPECT_GT(res4, res2);
  EXPECT_NEAR(double(res2) / res4, 3.0 / 5.0, 0.02);  // mean + 2 terms of mean + 4
  EXPECT_GT(coef2, 0u);
  EXPECT_EQ(res_off, 0u);
  EXPECT_EQ(coef_off, 0u);
}

TEST(RenderSpmm, GltfExtensionBindsAnSpmmFile) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(SPMMRT_BINARY_DIR) / "tests/render/tmp_gltf";
  fs::create_directories(dir / "mats");
  spmm::write_spmm(lambert_spmm(0.5f), (dir / "mats/flat.spmm").string());
  // a floor quad facing +y, with uvs
  float pos[] = {-50, 0, -50, -50, 0, 50, 50, 0, 50, 50, 0, -50};
  float nrm[] = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
  float uv[] = {0, 0, 0, 1, 1, 1, 1, 0};
  uint16_t idx[] = {0, 1, 2, 0, 2, 3};
  {
    std::ofstream b(dir / "floor.bin", std::ios::binary);
    b.write(reinterpret_cast<const char*>(pos), sizeof(pos));
    b.write(reinterpret_cast<const char*>(nrm), sizeof(nrm));
    b.write(reinterpret_cast<const char*>(uv), sizeof(uv));
    b.write(reinterpret_cast<const char*>(idx), sizeof(idx));
  }
  std::ofstream(dir / "floor.gltf") << R"({
 "asset": {"version": "2.0"}, "extensionsUsed": ["SPMMRT_materials_spmm", "KHR_lights_punctual"],
 "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 5.0}]}},
 "buffers": [{"uri": "floor.bin", "byteLength": 140}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 48},
                 {"buffer": 0, "byteOffset": 96, "byteLength": 32}, {"buffer": 0, "byteOffset": 128, "byteLength": 12}],
 "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-50, 0, -50], "max": [50, 0, 50]},
               {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
               {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
               {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}],
 "materials": [{"name": "cloth", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.2, 0.2, 1]},
                "extensions": {"SPMMRT_materials_spmm": {"uri": "mats/flat.spmm", "uvScale": 2.0}}}],
 "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
 "cameras": [{"type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.01}}],
 "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0, 1, 0], "rotation": [-0.7071068, 0, 0, 0.7071068]},
           {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0, 2, 0]}],
 "scenes": [{"nodes": [0, 1, 2]}], "scene": 0
})";
  Scene scene = load_gltf((dir / "floor.gltf").string());
  std::vector<spmm::Material> spmms = bind_spmm_materials(scene, {});
  ASSERT_EQ(spmms.size(), 1u);
  EXPECT_EQ(scene.materials[0].spmm, 0);
  EXPECT_FLOAT_EQ(scene.materials[0].spmm_uv_scale, 2.0f);
  RenderSettings rs = small();
  rs.ao = false;
  Image with = render(scene, rs, spmms, 2);
  // the fallback core material (albedo 0.2) renders darker than the SPMM (albedo 0.5): 2.5x
  Scene fallback = load_gltf((dir / "floor.gltf").string());
  Image without = render(fallback, rs, {}, 2);
  double sw = 0, so = 0;
  for (size_t i = 0; i < with.pixels.size(); ++i) sw += with.pixels[i], so += without.pixels[i];
  EXPECT_NEAR(sw / so, 2.5, 1e-3);
  // command-line style binding overrides the file's
  Scene again = load_gltf((dir / "floor.gltf").string());
  auto b = parse_spmm_binding("cloth=" + (dir / "mats/flat.spmm").string() + ":4");
  EXPECT_FLOAT_EQ(b.uv_scale, 4.0f);
  std::vector<spmm::Material> s2 = bind_spmm_materials(again, {b});
  EXPECT_EQ(s2.size(), 1u);
  EXPECT_FLOAT_EQ(again.materials[0].spmm_uv_scale, 4.0f);
  EXPECT_THROW(parse_spmm_binding("cloth"), InputError);
  EXPECT_THROW(bind_spmm_materials(again, {parse_spmm_binding("nosuch=" + (dir / "mats/flat.spmm").string())}), InputError);
}

TEST(RenderSpmm, AllFeaturesKernelRendersTheSameImage) {
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  RenderSettings rs = small();
  Renderer special(ctx(), s, rs, spmms);
  rs.all_features = true;
  Renderer all(ctx(), s, rs, spmms);
  EXPECT_NE(special.variant().key(), all.variant().key());
  EXPECT_NE(special.variant().brdf_models, 0x7fu);  // the presets use a subset of the models
  for (int f = 0; f < 2; ++f) special.render_frame(), all.render_frame();
  EXPECT_LT(max_abs_diff(special.resolve(), all.resolve()), 1e-6);
}

TEST(RenderSpmm, HoistedAndPerLightSetupRenderTheSameImage) {
  // SPMM_HOIST=0 (RenderSettings::spmm_hoist = false) recomputes the light-independent SPMM
  // work for every light, the paper's original data flow, kept to measure the hoisting
  // (perf/hoist_bench). The work is a pure function of the shading point, so the image must
  // not change; two point lights make the per-light path run more than once per point.
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  for (int k = 0; k < 2; ++k) {
    PunctualLight pl;
    pl.position = glm::vec3(-0.1f + 0.2f * float(k), 0.45f, 0.05f);  // inside the box (builtin.cpp)
    pl.intensity = 0.1f;
    s.lights.push_back(pl);
  }
  RenderSettings rs = small();
  Renderer hoisted(ctx(), s, rs, spmms);
  rs.spmm_hoist = false;
  Renderer per_light(ctx(), s, rs, spmms);
  EXPECT_EQ(per_light.variant().key(), hoisted.variant().key() + ".nohoist");
  for (int f = 0; f < 2; ++f) hoisted.render_frame(), per_light.render_frame();
  Image a = hoisted.resolve(), b = per_light.resolve();
  double m = 0;
  for (float v : a.pixels) m += v;
  EXPECT_GT(m, 0.0);
  EXPECT_EQ(max_abs_diff(a, b), 0.0);
}

TEST(RenderSpmm, RenderIsLinearInTheBasisWeights) {
  // Without the residual the BTF is linear in the weights alpha_j (equation 1), and with the
  // same seed every sample follows the same path: I(2w) - I(0) = 2 (I(w) - I(0)) per pixel.
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  RenderSettings rs = small();
  rs.residual = false;
  Renderer r(ctx(), s, rs, spmms);
  auto frames = [&] {
    for (int f = 0; f < 3; ++f) r.render_frame();
    return r.resolve();
  };
  Image i1 = frames();
  std::vector<float> w0 = r.spmm_material(0)->weights;
  for (float& w : r.spmm_material(0)->weights) w *= 2.0f;
  std::vector<std::string> up = r.spmm_tables_changed(0);
  EXPECT_EQ(r.frames(), 0u);  // an edit resets accumulation
  EXPECT_NE(std::find(up.begin(), up.end(), "weights"), up.end());
  EXPECT_EQ(std::find(up.begin(), up.end(), "dict"), up.end());  // only changed tables re-uploaded
  Image i2 = frames();
  for (float& w : r.spmm_material(0)->weights) w = 0.0f;
  r.spmm_tables_changed(0);
  Image i0 = frames();
  size_t changed = 0;
  for (size_t i = 0; i < i1.pixels.size(); ++i) {
    double a = i1.pixels[i] - i0.pixels[i], b = i2.pixels[i] - i0.pixels[i];
    if (std::fabs(a) > 1e-6) ++changed;
    ASSERT_NEAR(b, 2 * a, 1e-5 + 1e-4 * std::fabs(a)) << "value " << i;
  }
  EXPECT_GT(changed, i1.pixels.size() / 50);  // the edited box covers part of the image
  r.spmm_material(0)->weights = w0;
  r.spmm_tables_changed(0);
  Image back = frames();
  EXPECT_EQ(back.pixels, i1.pixels);  // restoring the weights restores the image exactly
}

TEST(RenderSpmm, SpmmSceneConverges) {
  Scene s = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(s);
  RenderSettings rs = small();
  rs.width = rs.height = 24;
  rs.seed = 1000;
  Renderer ref(ctx(), s, rs, spmms);
  for (int f = 0; f < 2048; ++f) ref.render_frame();
  Image reference = ref.resolve();
  rs.seed = 1;
  Renderer r(ctx(), s, rs, spmms);
  std::vector<double> ns, errs;
  for (uint32_t n = 2; n <= 128; n *= 2) {
    while (r.frames() < n) r.render_frame();
    Image img = r.resolve();
    double e = 0;
    for (size_t i = 0; i < img.pixels.size(); ++i) e += std::pow(img.pixels[i] - reference.pixels[i], 2);
    ns.push_back(std::log(double(n)));
    errs.push_back(0.5 * std::log(e / img.pixels.size()));
  }
  // least-squares slope of log RMSE against log N (the reference has 16x the largest N)
  double mx = 0, my = 0;
  for (size_t i = 0; i < ns.size(); ++i) mx += ns[i], my += errs[i];
  mx /= ns.size();
  my /= ns.size();
  double num = 0, den = 0;
  for (size_t i = 0; i < ns.size(); ++i) num += (ns[i] - mx) * (errs[i] - my), den += (ns[i] - mx) * (ns[i] - mx);
  std::printf("SPMM Cornell box: log-log slope of RMSE vs spp = %.3f\n", num / den);
  EXPECT_NEAR(num / den, -0.5, 0.12);
}
