// Scene helpers shared by the loaders: bounds, default framing camera, one-line description.
#include "scene/scene.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace spmmrt {

uint32_t Scene::add_material(const std::string& name, glm::vec3 albedo, glm::vec3 emission) {
  Material m;
  m.name = name;
  m.base_color = albedo;
  m.emission = emission;
  m.metallic = 0.0f;
  m.roughness = 1.0f;
  materials.push_back(m);
  return uint32_t(materials.size() - 1);
}

void Scene::compute_bounds() {
  if (positions.empty()) {
    bounds_min = bounds_max = glm::vec3(0.0f);
    return;
  }
  bounds_min = bounds_max = positions[0];
  for (const glm::vec3& p : positions) {
    bounds_min = glm::min(bounds_min, p);
    bounds_max = glm::max(bounds_max, p);
  }
}

Camera frame_bounds(const Scene& scene) {
  glm::vec3 lo = scene.bounds_min, hi = scene.bounds_max;
  if (!(hi.x >= lo.x && hi.y >= lo.y && hi.z >= lo.z)) lo = hi = glm::vec3(0.0f);
  const glm::vec3 center = 0.5f * (lo + hi);
  float radius = 0.5f * glm::length(hi - lo);
  if (!(radius > 0.0f) || !std::isfinite(radius)) radius = 1.0f;
  Camera cam;
  cam.name = "<framed bounds>";
  cam.yfov = 0.6911f;  // 39.6 degrees, the glTF sample viewer's default
  cam.aspect = 0.0f;
  // A sphere of radius r seen from distance d subtends a half-angle asin(r / d): d = r / sin(fov/2)
  // puts it exactly inside the vertical field of view; 5 % margin.
  const float d = 1.05f * radius / std::sin(0.5f * cam.yfov);
  cam.forward = glm::vec3(0, 0, -1);
  cam.up = glm::vec3(0, 1, 0);
  cam.eye = center + glm::vec3(0, 0, d);
  return cam;
}

std::string describe(const Scene& s) {
  size_t emissive = 0, mirror = 0, spmm = 0;
  for (const Material& m : s.materials) {
    if (m.emission.x > 0 || m.emission.y > 0 || m.emission.z > 0) ++emissive;
    if (m.mirror) ++mirror;
    if (!m.spmm_uri.empty() || m.spmm >= 0) ++spmm;
  }
  std::ostringstream o;
  o << s.source << ": " << s.triangles.size() << " triangles, " << s.positions.size()
    << " vertices, " << s.materials.size() << " materials (" << emissive << " emissive, " << mirror
    << " mirror, " << spmm << " spmm), " << s.lights.size() << " lights, " << s.cameras.size()
    << " cameras, " << s.textures.size() << " textures, " << s.warnings.size() << " warnings";
  o << "; bounds [" << s.bounds_min.x << ", " << s.bounds_min.y << ", " << s.bounds_min.z << "] - ["
    << s.bounds_max.x << ", " << s.bounds_max.y << ", " << s.bounds_max.z << "]";
  return o.str();
}

}  // namespace spmmrt
