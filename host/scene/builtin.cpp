// The built-in Cornell box: the Cornell University Program of Computer Graphics measured data
// ("Cornell Box Data", https://www.graphics.cornell.edu/online/box/data.html), in millimetres,
// converted to this engine's frame. The original frame has +Y up and the camera at
// (278, 273, -800) looking down +Z, so the red wall (x ~ 556) is on the viewer's left. We rotate
// 180 degrees about +Y (x, z) -> (-x, -z) (a rotation: handedness is kept), centre the room on
// the Y axis and scale to metres:
//   x' = (278 - x) / 1000,   y' = y / 1000,   z' = (279.6 - z) / 1000.
// The camera then sits at z' = +1.0796 looking down -Z into the open side (glTF convention),
// red wall at x' ~ -0.278 (left), green wall at x' = +0.278 (right), back wall at z' = -0.2796.
#include <cmath>

#include "scene/scene.h"

namespace spmmrt {
namespace {

glm::vec3 cb(float x, float y, float z) {
  return glm::vec3((278.0f - x) / 1000.0f, y / 1000.0f, (279.6f - z) / 1000.0f);
}

struct Builder {
  Scene& s;
  // One quad p0..p3 (in order around the face) as two triangles with flat normals. `toward` is a
  // point the front face must see (room centre for walls, outside for box faces is given as
  // the box centre with `away` = true): each triangle is wound so its geometric normal
  // cross(e1, e2) points that way, and the shading normal equals the geometric one.
  void quad(glm::vec3 p0, glm::vec3 p1, glm::vec3 p2, glm::vec3 p3, glm::vec3 ref, bool away,
            uint32_t material, uint32_t node) {
    const glm::vec3 ps[4] = {p0, p1, p2, p3};
    const glm::vec2 uvs[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    const int tri[2][3] = {{0, 1, 2}, {0, 2, 3}};
    for (const auto& t : tri) {
      int i0 = t[0], i1 = t[1], i2 = t[2];
      glm::vec3 n = glm::normalize(glm::cross(ps[i1] - ps[i0], ps[i2] - ps[i0]));
      const glm::vec3 c = (ps[i0] + ps[i1] + ps[i2]) / 3.0f;
      const float side = glm::dot(n, ref - c);
      if (away ? side > 0 : side < 0) {
        std::swap(i1, i2);
        n = -n;
      }
      const uint32_t b = uint32_t(s.positions.size());
      for (int k : {i0, i1, i2}) {
        s.positions.push_back(ps[k]);
        s.normals.push_back(n);
        s.uvs.push_back(uvs[k]);
      }
      s.triangles.emplace_back(b, b + 1, b + 2);
      s.tri_material.push_back(material);
      s.tri_node.push_back(node);
    }
  }
  uint32_t material(const std::string& name, glm::vec3 albedo, glm::vec3 emission = glm::vec3(0.0f)) {
    return s.add_material(name, albedo, emission);
  }
  uint32_t node(const std::string& name) {
    s.node_names.push_back(name);
    return uint32_t(s.node_names.size() - 1);
  }
  // A box from its top face (4 corners at height h, listed around the face) down to y = 0.
  void box(const glm::vec3 top_mm[4], uint32_t material, uint32_t node) {
    glm::vec3 t[4], b[4], centre(0.0f);
    for (int i = 0; i < 4; ++i) {
      t[i] = cb(top_mm[i].x, top_mm[i].y, top_mm[i].z);
      b[i] = cb(top_mm[i].x, 0.0f, top_mm[i].z);
      centre += 0.125f * (t[i] + b[i]);
    }
    quad(t[0], t[1], t[2], t[3], centre, true, material, node);  // top
    for (int i = 0; i < 4; ++i) {
      const int j = (i + 1) % 4;
      quad(b[i], b[j], t[j], t[i], centre, true, material, node);  // sides
    }
    // The bottom face rests on the floor and is never visible: omitted, like the original data.
  }
};

}  // namespace

Scene builtin_cornell_box() {
  Scene s;
  s.source = "<builtin cornell box>";
  Builder b{s};
  // Classic albedos (e.g. pbrt-v4 / Mitsuba cornell-box scenes, derived from the measured
  // spectral reflectances).
  const uint32_t white = b.material("white", glm::vec3(0.73f));
  const uint32_t red = b.material("red", glm::vec3(0.63f, 0.065f, 0.05f));
  const uint32_t green = b.material("green", glm::vec3(0.14f, 0.45f, 0.091f));
  // Radiance (17, 12, 4) (cd/m^2 in our units): the commonly used RGB fit of the measured lamp
  // spectrum, which exposes the box well at exposure 1.
  const uint32_t light = b.material("light", glm::vec3(0.78f), glm::vec3(17.0f, 12.0f, 4.0f));
  const uint32_t short_box = b.material("short_box", glm::vec3(0.73f));
  const uint32_t tall_box = b.material("tall_box", glm::vec3(0.73f));

  const uint32_t n_floor = b.node("floor"), n_ceiling = b.node("ceiling"), n_back = b.node("back_wall"),
                 n_left = b.node("left_wall_red"), n_right = b.node("right_wall_green"),
                 n_short = b.node("short_box"), n_tall = b.node("tall_box"), n_light = b.node("light");

  // Room centre, the reference every wall must face.
  const glm::vec3 centre = cb(278.0f, 274.4f, 279.6f);
  b.quad(cb(552.8f, 0, 0), cb(0, 0, 0), cb(0, 0, 559.2f), cb(549.6f, 0, 559.2f), centre, false, white, n_floor);
  b.quad(cb(556.0f, 548.8f, 0), cb(556.0f, 548.8f, 559.2f), cb(0, 548.8f, 559.2f), cb(0, 548.8f, 0), centre, false,
         white, n_ceiling);
  b.quad(cb(549.6f, 0, 559.2f), cb(0, 0, 559.2f), cb(0, 548.8f, 559.2f), cb(556.0f, 548.8f, 559.2f), centre, false,
         white, n_back);
  b.quad(cb(0, 0, 559.2f), cb(0, 0, 0), cb(0, 548.8f, 0), cb(0, 548.8f, 559.2f), centre, false, green, n_right);
  b.quad(cb(552.8f, 0, 0), cb(549.6f, 0, 559.2f), cb(556.0f, 548.8f, 559.2f), cb(556.0f, 548.8f, 0), centre, false,
         red, n_left);

  const glm::vec3 short_top[4] = {{130.0f, 165.0f, 65.0f}, {82.0f, 165.0f, 225.0f}, {240.0f, 165.0f, 272.0f},
                                  {290.0f, 165.0f, 114.0f}};
  const glm::vec3 tall_top[4] = {{423.0f, 330.0f, 247.0f}, {265.0f, 330.0f, 296.0f}, {314.0f, 330.0f, 456.0f},
                                 {472.0f, 330.0f, 406.0f}};
  b.box(short_top, short_box, n_short);
  b.box(tall_top, tall_box, n_tall);

  // The light: 130 x 105 mm in the measured data, flush with the ceiling (y = 548.8); lowered
  // by 0.8 mm so it does not coincide with the ceiling, facing down (-Y).
  const float ly = 548.0f;
  const glm::vec3 below = cb(278.0f, 0.0f, 279.5f);
  b.quad(cb(343.0f, ly, 227.0f), cb(343.0f, ly, 332.0f), cb(213.0f, ly, 332.0f), cb(213.0f, ly, 227.0f), below, false,
         light, n_light);

  // Camera: eye (278, 273, -800) looking +Z in the original frame, vertical fov 39.3 degrees
  // (35 mm lens, 25 mm film: 2 atan(12.5 / 35)).
  Camera cam;
  cam.name = "cornell";
  cam.eye = cb(278.0f, 273.0f, -800.0f);
  cam.forward = glm::vec3(0, 0, -1);
  cam.up = glm::vec3(0, 1, 0);
  cam.yfov = 2.0f * std::atan(12.5f / 35.0f);
  cam.aspect = 0.0f;  // the classic image is square; 0 lets the output size decide
  s.cameras.push_back(cam);

  s.compute_bounds();
  return s;
}

}  // namespace spmmrt
