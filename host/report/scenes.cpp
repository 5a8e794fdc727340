#include "report/scenes.h"

#include <algorithm>
#include <cmath>

#include "render/spmm_binding.h"
#include "spmm/synth.h"

namespace spmmrt::report {

namespace {

const char* kPresetPrefix = "preset:";

spmm::Material synth(const std::string& name, uint32_t res, const std::string& ctx) {
  spmm::SynthOptions so;
  so.resolution = res;
  so.npca = 4;
  try {
    return spmm::synth_preset(name, so);
  } catch (const InputError& e) {
    throw InputError(ctx + ": " + e.what());
  }
}

int material_index(const Scene& s, const std::string& target, const std::string& ctx) {
  for (size_t i = 0; i < s.materials.size(); ++i)
    if (s.materials[i].name == target) return int(i);
  char* end = nullptr;
  long idx = std::strtol(target.c_str(), &end, 10);
  if (!target.empty() && end && *end == '\0' && idx >= 0 && size_t(idx) < s.materials.size()) return int(idx);
  throw InputError(ctx + ": material '" + target + "' does not exist in " + s.source);
}

}  // namespace

Scene sphere_scene() {
  Scene s;
  s.source = "<report sphere scene>";
  const uint32_t floor_m = s.add_material("floor", glm::vec3(0.5f), glm::vec3(0.0f));
  const uint32_t sphere_m = s.add_material("sphere", glm::vec3(0.73f), glm::vec3(0.0f));
  const uint32_t light_m = s.add_material("light", glm::vec3(0.78f), glm::vec3(20.0f));
  s.node_names = {"floor", "sphere", "light"};
  auto quad = [&](glm::vec3 p0, glm::vec3 p1, glm::vec3 p2, glm::vec3 p3, uint32_t mat, uint32_t node) {
    // p0..p3 counter-clockwise seen from the side the normal points to
    glm::vec3 n = glm::normalize(glm::cross(p1 - p0, p2 - p0));
    uint32_t b = uint32_t(s.positions.size());
    const glm::vec3 ps[4] = {p0, p1, p2, p3};
    const glm::vec2 uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int k = 0; k < 4; ++k) {
      s.positions.push_back(ps[k]);
      s.normals.push_back(n);
      s.uvs.push_back(uv[k]);
    }
    s.triangles.emplace_back(b, b + 1, b + 2);
    s.triangles.emplace_back(b, b + 2, b + 3);
    for (int k = 0; k < 2; ++k) {
      s.tri_material.push_back(mat);
      s.tri_node.push_back(node);
    }
  };
  quad({-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {-2, 0, -2}, floor_m, 0);  // normal +Y
  // Sphere, centre (0, 0.5, 0), radius 0.5; theta from +Y, phi around Y.
  const int nu = 48, nv = 24;
  const glm::vec3 c(0, 0.5f, 0);
  const uint32_t base = uint32_t(s.positions.size());
  for (int j = 0; j <= nv; ++j) {
    float th = float(M_PI) * float(j) / nv;
    for (int i = 0; i <= nu; ++i) {
      float ph = 2.0f * float(M_PI) * float(i) / nu;
      glm::vec3 n(std::sin(th) * std::cos(ph), std::cos(th), -std::sin(th) * std::sin(ph));
      s.positions.push_back(c + 0.5f * n);
      s.normals.push_back(n);
      s.uvs.emplace_back(float(i) / nu, float(j) / nv);
    }
  }
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      uint32_t a = base + uint32_t(j * (nu + 1) + i), b = a + 1, d = a + uint32_t(nu + 1), e = d + 1;
      // outward winding: (a, d, e) and (a, e, b) with theta growing downwards
      if (j > 0) {
        s.triangles.emplace_back(a, d, b);
        s.tri_material.push_back(sphere_m);
        s.tri_node.push_back(1);
      }
      if (j < nv - 1) {
        s.triangles.emplace_back(b, d, e);
        s.tri_material.push_back(sphere_m);
        s.tri_node.push_back(1);
      }
    }
  // Light: 0.6 x 0.6 m at height 2, in front and to the left of the sphere, facing down (-Y).
  quad({-1.1f, 2.0f, 0.2f}, {-0.5f, 2.0f, 0.2f}, {-0.5f, 2.0f, 0.8f}, {-1.1f, 2.0f, 0.8f}, light_m, 2);
  Camera cam;
  cam.name = "report";
  cam.eye = glm::vec3(0, 0.9f, 2.4f);
  glm::vec3 target(0, 0.45f, 0);
  cam.forward = glm::normalize(target - cam.eye);
  cam.up = glm::normalize(glm::cross(glm::cross(cam.forward, glm::vec3(0, 1, 0)), cam.forward));
  cam.yfov = 0.55f;
  s.cameras.push_back(cam);
  s.compute_bounds();
  return s;
}

ReportScene load_report_scene(const std::string& spec, const std::vector<std::string>& materials, uint32_t synth_res) {
  ReportScene r;
  std::vector<spmm::Material> existing;
  if (spec.empty() || spec == "builtin") {
    r.scene = builtin_cornell_box();
    existing = bind_builtin_spmm(r.scene);
    r.label = "builtin";
  } else if (spec.rfind("sphere:", 0) == 0 || spec == "sphere") {
    std::string preset = spec == "sphere" ? "wool" : spec.substr(7);
    r.scene = sphere_scene();
    existing.push_back(synth(preset, synth_res, "scene '" + spec + "'"));
    Material& m = r.scene.materials[1];
    m.spmm = 0;
    m.spmm_uv_scale = 3.0f;
    r.label = "sphere:" + preset;
  } else {
    r.scene = load_gltf(spec);
    r.label = spec;
  }
  std::vector<SpmmBinding> file_bindings;
  for (const std::string& text : materials) {
    SpmmBinding b = parse_spmm_binding(text);
    if (b.file.rfind(kPresetPrefix, 0) == 0) {
      Material& m = r.scene.materials[size_t(material_index(r.scene, b.target, "--material '" + text + "'"))];
      existing.push_back(synth(b.file.substr(7), synth_res, "--material '" + text + "'"));
      m.spmm = int(existing.size()) - 1;
      if (b.uv_scale > 0) m.spmm_uv_scale = b.uv_scale;
    } else {
      file_bindings.push_back(b);
    }
  }
  r.spmms = bind_spmm_materials(r.scene, file_bindings, std::move(existing));
  return r;
}

double mean_basis_functions(const spmm::Material& m) {
  if (m.num_functions.empty()) return 0;
  double s = 0;
  for (uint8_t n : m.num_functions) s += n;
  return s / double(m.num_functions.size());
}

ReportScene lambertian_twin(const ReportScene& in) {
  ReportScene out;
  out.scene = in.scene;
  out.label = in.label + " (all Lambertian)";
  std::vector<std::array<double, 3>> albedo;
  for (const spmm::Material& m : in.spmms) albedo.push_back(spmm_mean_albedo(m));
  for (Material& m : out.scene.materials) {
    if (m.spmm < 0 || size_t(m.spmm) >= albedo.size()) {
      m.spmm = -1;
      continue;
    }
    const auto& a = albedo[size_t(m.spmm)];
    m.base_color = glm::vec3(float(std::clamp(a[0], 0.0, 1.0)), float(std::clamp(a[1], 0.0, 1.0)),
                             float(std::clamp(a[2], 0.0, 1.0)));
    m.base_texture = -1;
    m.spmm = -1;
    m.spmm_uri.clear();
  }
  return out;
}

}  // namespace spmmrt::report
