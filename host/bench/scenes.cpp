// Benchmark and scalability scenes (scenes.h).
#include "bench/scenes.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "render/spmm_binding.h"
#include "spmm/synth.h"

namespace spmmrt::bench {

namespace {

// Synthesized presets, by (preset, seed): synthesis costs ~1 s each here and the study builds
// the same variants many times. Deterministic, so a cached copy equals a fresh one.
spmm::Material synth_cached(const std::string& preset, uint32_t seed) {
  static std::map<std::pair<std::string, uint32_t>, spmm::Material> cache;
  auto key = std::make_pair(preset, seed);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  spmm::SynthOptions so;
  so.resolution = 32;  // as bind_builtin_spmm
  so.npca = 4;
  so.seed = seed;
  return cache.emplace(key, spmm::synth_preset(preset, so)).first->second;
}

int material_index(const Scene& s, const std::string& name) {
  for (size_t i = 0; i < s.materials.size(); ++i)
    if (s.materials[i].name == name) return int(i);
  throw InputError("benchmark scene " + s.source + ": no material \"" + name + "\"");
}

uint32_t add_node(Scene& s, const std::string& name) {
  s.node_names.push_back(name);
  return uint32_t(s.node_names.size() - 1);
}

// Quad p0..p3 (counter-clockwise seen from the side `normal` points to), two triangles, flat
// normal, uv (0,0)..(1,1).
void add_quad(Scene& s, const glm::vec3 p[4], glm::vec3 normal, uint32_t material, uint32_t node) {
  const glm::vec2 uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const uint32_t b = uint32_t(s.positions.size());
  for (int i = 0; i < 4; ++i) {
    s.positions.push_back(p[i]);
    s.normals.push_back(normal);
    s.uvs.push_back(uv[i]);
  }
  const glm::uvec3 tris[2] = {{b, b + 1, b + 2}, {b, b + 2, b + 3}};
  for (glm::uvec3 t : tris) {
    // Wind so that the geometric normal agrees with `normal`.
    const glm::vec3 g = glm::cross(s.positions[t.y] - s.positions[t.x], s.positions[t.z] - s.positions[t.x]);
    if (glm::dot(g, normal) < 0) std::swap(t.y, t.z);
    s.triangles.push_back(t);
    s.tri_material.push_back(material);
    s.tri_node.push_back(node);
  }
}

// The ceiling lamp quad becomes plain white (no area light).
void remove_ceiling_light(Scene& s) {
  const uint32_t light = uint32_t(material_index(s, "light"));
  const uint32_t white = uint32_t(material_index(s, "white"));
  for (uint32_t& m : s.tri_material)
    if (m == light) m = white;
}

// Front "softbox": the lamp's material moved to a 0.2 x 0.1 m quad above and just in front of
// the camera, facing the room (-Z, tilted down), out of the field of view.
void add_front_light(Scene& s) {
  remove_ceiling_light(s);
  const uint32_t light = uint32_t(material_index(s, "light"));
  const Camera& cam = s.cameras.at(0);
  const glm::vec3 c = cam.eye + glm::vec3(0.0f, 0.24f, -0.05f);
  const glm::vec3 n = glm::normalize(glm::vec3(0.0f, -0.45f, -1.0f));
  const glm::vec3 right(1, 0, 0), up = glm::normalize(glm::cross(right, n));
  const glm::vec3 p[4] = {c - 0.1f * right - 0.05f * up, c + 0.1f * right - 0.05f * up,
                          c + 0.1f * right + 0.05f * up, c - 0.1f * right + 0.05f * up};
  add_quad(s, p, n, light, add_node(s, "front_light"));
}

// Rectangle on the plane at kQuadDistance in front of the camera, in normalized image
// coordinates sx, sy in [-1, 1] (sx = -1 left edge, sy = -1 bottom), matching the pinhole
// camera of kernels/common/types.h (u scaled by tan(yfov/2) * aspect, v by tan(yfov/2)).
void add_screen_quad(Scene& s, float x0, float x1, float y0, float y1, float aspect, uint32_t material,
                     uint32_t node) {
  const Camera& cam = s.cameras.at(0);
  const glm::vec3 f = cam.forward, up = cam.up, right = glm::normalize(glm::cross(f, up));
  const float th = std::tan(0.5f * cam.yfov);
  const float d = kQuadDistance;
  auto at = [&](float sx, float sy) { return cam.eye + d * (f + sx * th * aspect * right + sy * th * up); };
  const glm::vec3 p[4] = {at(x0, y0), at(x1, y0), at(x1, y1), at(x0, y1)};
  add_quad(s, p, -f, material, node);
}

}  // namespace

BenchScene cornell_spmm() {
  // Built once per process (bind_builtin_spmm synthesizes two presets); callers get copies.
  static const BenchScene cached = [] {
    BenchScene b{builtin_cornell_box(), {}};
    b.spmms = bind_builtin_spmm(b.scene);
    return b;
  }();
  return cached;
}

BenchScene cornell_lambert() { return BenchScene{builtin_cornell_box(), {}}; }

BenchScene cornell_point_lights(int k) {
  if (k < 1 || k > 16) throw InputError("benchmark scene: point light count " + std::to_string(k) + " not in 1..16");
  BenchScene b = cornell_spmm();
  remove_ceiling_light(b.scene);
  for (int i = 0; i < k; ++i) {
    PunctualLight l;
    l.name = "point" + std::to_string(i);
    l.kind = LightKind::Point;
    const int gx = i % 4, gz = i / 4;
    // 4 x 4 grid, 0.1 m spacing, centred under the ceiling (y = 0.5 m, ceiling at 0.5488).
    l.position = glm::vec3(-0.15f + 0.1f * float(gx), 0.5f, -0.15f + 0.1f * float(gz));
    l.color = glm::vec3(1.0f, 0.85f, 0.6f);
    l.intensity = 0.3f / float(k);
    b.scene.lights.push_back(l);
  }
  b.scene.compute_bounds();
  return b;
}

BenchScene cornell_mesh_grid(const Scene& mesh, int copies) {
  if (mesh.triangles.empty()) throw InputError("benchmark mesh " + mesh.source + ": no triangles");
  if (copies < 1) throw InputError("benchmark scene: mesh copies must be >= 1");
  BenchScene b = cornell_spmm();
  Scene& s = b.scene;
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (const glm::uvec3& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, mesh.positions[t[k]]);
      hi = glm::max(hi, mesh.positions[t[k]]);
    }
  const glm::vec3 ext = hi - lo;
  const int g = int(std::ceil(std::sqrt(double(copies))));
  const float floor_half = 0.25f;  // the grid covers [-0.25, 0.25]^2 of the 0.556 m floor
  const float cell = 2.0f * floor_half / float(g);
  const float scale = 0.9f * cell / std::max({ext.x, ext.z, 1e-12f});
  const uint32_t mat = s.add_material("grid_mesh", glm::vec3(0.75f));
  const uint32_t node = add_node(s, "grid_mesh");
  for (int c = 0; c < copies; ++c) {
    const int gx = c % g, gz = c / g;
    const glm::vec3 origin(-floor_half + cell * (float(gx) + 0.5f), 0.0f, -floor_half + cell * (float(gz) + 0.5f));
    const glm::vec3 base_c(0.5f * (lo.x + hi.x), lo.y, 0.5f * (lo.z + hi.z));
    const uint32_t base = uint32_t(s.positions.size());
    for (size_t v = 0; v < mesh.positions.size(); ++v) {
      s.positions.push_back(origin + scale * (mesh.positions[v] - base_c));
      s.normals.push_back(v < mesh.normals.size() ? mesh.normals[v] : glm::vec3(0, 1, 0));
      s.uvs.push_back(v < mesh.uvs.size() ? mesh.uvs[v] : glm::vec2(0.0f));
    }
    for (const glm::uvec3& t : mesh.triangles) {
      s.triangles.push_back(t + glm::uvec3(base));
      s.tri_material.push_back(mat);
      s.tri_node.push_back(node);
    }
  }
  s.compute_bounds();
  return b;
}

PresetVariant patch_variant(int i) {
  const std::vector<std::string> names = spmm::synth_preset_names();
  return PresetVariant{names[size_t(i) % names.size()], uint32_t(1 + i / int(names.size()))};
}

BenchScene cornell_spmm_patches(int distinct, float aspect) {
  if (distinct < 1 || distinct > 8)
    throw InputError("benchmark scene: distinct SPMM count " + std::to_string(distinct) + " not in 1..8");
  BenchScene b = cornell_lambert();
  add_front_light(b.scene);
  for (int i = 0; i < distinct; ++i) {
    const PresetVariant v = patch_variant(i);
    b.spmms.push_back(synth_cached(v.preset, v.seed));
  }
  for (int i = 0; i < 8; ++i) {
    const uint32_t m = b.scene.add_material("patch" + std::to_string(i), glm::vec3(0.7f));
    b.scene.materials[m].spmm = i % distinct;
    b.scene.materials[m].spmm_uv_scale = 2.0f;
    const float x0 = -1.0f + 0.25f * float(i), x1 = x0 + 0.25f;
    add_screen_quad(b.scene, x0, x1, -0.5f, 0.5f, aspect, m, add_node(b.scene, "patch" + std::to_string(i)));
  }
  b.scene.compute_bounds();
  return b;
}

BenchScene cornell_spmm_fraction(double fraction, float aspect) {
  if (!(fraction >= 0.0 && fraction <= 1.0))
    throw InputError("benchmark scene: SPMM pixel fraction " + std::to_string(fraction) + " not in [0, 1]");
  BenchScene b = cornell_lambert();
  add_front_light(b.scene);
  b.spmms.push_back(synth_cached("wool", 1));
  if (fraction > 0.0) {
    const uint32_t m = b.scene.add_material("spmm_quad", glm::vec3(0.7f));
    b.scene.materials[m].spmm = 0;
    b.scene.materials[m].spmm_uv_scale = 4.0f;
    // Slightly past the top/bottom edges so no row of pixel centres misses the quad; the right
    // edge falls exactly at the fraction of the width.
    add_screen_quad(b.scene, -1.0f, -1.0f + 2.0f * float(fraction), -1.01f, 1.01f, aspect, m,
                    add_node(b.scene, "spmm_quad"));
  }
  b.scene.compute_bounds();
  return b;
}

}  // namespace spmmrt::bench
