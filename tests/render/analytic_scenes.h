// Small analytic scenes with exact answers, built in memory, and the closed forms they are
// checked against.
#pragma once

#include <cmath>
#include <vector>

#include <glm/glm.hpp>

#include "scene/scene.h"

namespace spmmrt::testing {

inline int add_material(Scene& s, const std::string& name, glm::vec3 albedo, glm::vec3 emission = glm::vec3(0)) {
  return int(s.add_material(name, albedo, emission));
}

// Adds a planar polygon (a fan from vertex 0) with flat normal; winding sets the facing.
inline void add_polygon(Scene& s, const std::vector<glm::vec3>& pts, int material, uint32_t node = 0) {
  glm::vec3 n = glm::normalize(glm::cross(pts[1] - pts[0], pts[2] - pts[0]));
  uint32_t base = uint32_t(s.positions.size());
  for (const glm::vec3& p : pts) {
    s.positions.push_back(p);
    s.normals.push_back(n);
    s.uvs.push_back(glm::vec2(p.x, p.z));
  }
  for (uint32_t i = 1; i + 1 < pts.size(); ++i) {
    s.triangles.push_back(glm::uvec3(base, base + i, base + i + 1));
    s.tri_material.push_back(uint32_t(material));
    s.tri_node.push_back(node);
  }
}

// A square floor at y = 0 of half-size `half`, facing +y.
inline void add_floor(Scene& s, float half, int material) {
  add_polygon(s, {{-half, 0, -half}, {-half, 0, half}, {half, 0, half}, {half, 0, -half}}, material);
}

// A camera at height h looking straight down (-y), with "up" along -z.
inline Camera down_camera(float h, float yfov) {
  Camera c;
  c.eye = glm::vec3(0, h, 0);
  c.forward = glm::vec3(0, -1, 0);
  c.up = glm::vec3(0, 0, -1);
  c.yfov = yfov;
  return c;
}

// The point of the floor y = 0 seen through film coordinates (sx, sy) in [0,1]^2 of a
// down-looking camera at height h (square image).
inline glm::dvec3 floor_point(double sx, double sy, double h, double yfov) {
  double th = std::tan(0.5 * yfov);
  // camera basis: w = (0,-1,0), up = (0,0,-1), u = w x up = (1,0,0), v = u x w = (0,0,-1)
  double dx = (2 * sx - 1) * th, dz = -(1 - 2 * sy) * th;
  return glm::dvec3(dx * h, 0, dz * h);
}

// Form factor from a differential area at p with normal n to a planar polygon (Lambert 1760;
// see e.g. Baum, Rushmeier, Winget 1989, eq. 2): F = 1/(2 pi) sum_i Theta_i (n . Gamma_i),
// Gamma_i = unit normal of the plane through p, v_i, v_{i+1}. Independent of the renderer.
inline double polygon_form_factor(glm::dvec3 p, glm::dvec3 n, const std::vector<glm::dvec3>& poly) {
  double sum = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    glm::dvec3 a = glm::normalize(poly[i] - p), b = glm::normalize(poly[(i + 1) % poly.size()] - p);
    double theta = std::acos(glm::clamp(glm::dot(a, b), -1.0, 1.0));
    glm::dvec3 g = glm::cross(a, b);
    double gl = glm::length(g);
    if (gl < 1e-300) continue;
    sum += theta * glm::dot(n, g / gl);
  }
  return std::fabs(sum) / (2 * M_PI);
}

// A scene with exactly the requested features, for running every kernel variant.
inline Scene feature_scene(bool punctual, bool area, bool mirror, bool textured) {
  Scene s;
  s.source = "<features>";
  int floor = add_material(s, "floor", glm::vec3(0.7f));
  if (textured) {
    Texture t;
    t.width = t.height = 2;
    t.rgba8 = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};
    s.textures.push_back(t);
    s.materials[floor].base_texture = 0;
  }
  add_floor(s, 3.0f, floor);
  if (mirror) {
    int mm = add_material(s, "mirror", glm::vec3(0.9f));
    s.materials[mm].mirror = true;
    add_polygon(s, {{-1, 0, -1}, {1, 0, -1}, {1, 1.5f, -1}, {-1, 1.5f, -1}}, mm);
  }
  if (area) {
    int lm = add_material(s, "light", glm::vec3(0), glm::vec3(4.0f));
    add_polygon(s, {{-0.3f, 2, -0.3f}, {0.3f, 2, -0.3f}, {0.3f, 2, 0.3f}, {-0.3f, 2, 0.3f}}, lm);
  }
  if (punctual) {
    PunctualLight pl;
    pl.position = glm::vec3(0.5f, 1.5f, 0.5f);
    pl.intensity = 3.0f;
    s.lights.push_back(pl);
  }
  Camera c;
  c.eye = glm::vec3(0, 1.0f, 2.5f);
  c.forward = glm::normalize(glm::vec3(0, -0.4f, -1));
  c.up = glm::normalize(glm::cross(glm::cross(c.forward, glm::vec3(0, 1, 0)), c.forward));
  c.yfov = 1.0f;
  s.cameras.push_back(c);
  return s;
}


}  // namespace spmmrt::testing
