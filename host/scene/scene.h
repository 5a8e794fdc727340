// The host scene: everything loaded from glTF (or built in), flattened to world space.
// Loaders (gltf_loader.cpp, builtin.cpp) fill it; host/render turns it into device buffers.
#pragma once

#include <glm/glm.hpp>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace spmmrt {

// Input problem: names the file, the object and the field (exit code 2 at the CLI).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Wrap : uint8_t { Repeat = 0, Clamp = 1, Mirror = 2 };  // values match WRAP_* in types.h

struct Texture {
  std::string name;
  int width = 0, height = 0;
  std::vector<uint8_t> rgba8;  // sRGB-encoded RGBA, row 0 = top (glTF uv (0,0) is upper-left)
  Wrap wrap_s = Wrap::Repeat, wrap_t = Wrap::Repeat;
  bool nearest = false;  // magFilter NEAREST
};

// KHR_texture_transform: uv' = T * R * S * uv (glTF spec order), stored as a 2x3 matrix.
struct UvTransform {
  glm::vec3 row0{1, 0, 0};
  glm::vec3 row1{0, 1, 0};
};

struct Material {
  std::string name;
  glm::vec3 base_color{0.8f};  // linear; baseColorFactor rgb
  int base_texture = -1;       // index into Scene::textures
  UvTransform uv_transform;
  glm::vec3 emission{0.0f};    // emissiveFactor * KHR_materials_emissive_strength (cd/m^2)
  bool mirror = false;         // rule: metallicFactor >= 0.99 and roughnessFactor <= 0.01
  bool double_sided = false;
  float metallic = 1.0f, roughness = 1.0f;
  // SPMM binding (issue 3): index into the render's SPMM list, -1 for a plain material.
  int spmm = -1;
  float spmm_uv_scale = 1.0f;
  std::string spmm_uri;  // from the SPMMRT_materials_spmm extension, resolved against the file
};

enum class LightKind : uint8_t { Point = 0, Spot = 1, Directional = 2 };

struct PunctualLight {
  std::string name;
  LightKind kind = LightKind::Point;
  glm::vec3 position{0.0f};
  glm::vec3 direction{0, 0, -1};  // unit, direction light travels (spot/directional)
  glm::vec3 color{1.0f};
  float intensity = 1.0f;         // cd (point/spot) or lux (directional)
  float inner_cone = 0.0f, outer_cone = 0.7853982f;  // radians
  float range = 0.0f;             // 0 = infinite
};

struct Camera {
  std::string name;
  glm::vec3 eye{0, 0, 5};
  glm::vec3 forward{0, 0, -1};  // unit
  glm::vec3 up{0, 1, 0};        // unit, orthogonal to forward
  float yfov = 0.6911f;         // radians
  float aspect = 0.0f;          // 0: use the image's aspect ratio
};

// Triangle soup in world space with indexed shading attributes.
struct Scene {
  std::string source;  // file name, or "<builtin cornell box>"
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;   // unit, one per position (generated when absent)
  std::vector<glm::vec2> uvs;       // one per position (0,0 when absent)
  std::vector<glm::uvec3> triangles;
  std::vector<uint32_t> tri_material;  // per triangle, index into materials
  std::vector<uint32_t> tri_node;      // per triangle, index of the glTF node (mesh instance)
  std::vector<std::string> node_names; // indexed by tri_node values
  std::vector<Material> materials;
  std::vector<Texture> textures;
  std::vector<PunctualLight> lights;
  std::vector<Camera> cameras;
  std::vector<std::string> warnings;

  glm::vec3 bounds_min{0.0f}, bounds_max{0.0f};
  void compute_bounds();
  // Appends a plain (Lambertian, rough, non-metal) material; returns its index. Used by the
  // procedural scenes (built-in, benchmark and report scenes, tests).
  uint32_t add_material(const std::string& name, glm::vec3 albedo, glm::vec3 emission = glm::vec3(0.0f));
};

struct LoadOptions {
  bool load_textures = true;
  // When a primitive has no NORMAL: false = area-weighted smooth normals over the primitive's
  // shared vertices, true = flat (each triangle gets its own three vertices).
  bool flat_normals = false;
};

// Loads .gltf or .glb; throws InputError naming the file, object and field on any problem.
Scene load_gltf(const std::string& path, const LoadOptions& opts = {});

// The classic Cornell box (five walls, two boxes, a quad area light under the ceiling), in
// meters, +Y up, with a camera looking down -Z into the open side. Needs no files.
Scene builtin_cornell_box();

// A camera framing the scene bounds (used when the file has no camera): looks down -Z at the
// bounds' centre, far enough that the bounding sphere fits the vertical field of view (and the
// horizontal one for any image aspect >= 1).
Camera frame_bounds(const Scene& scene);

// One line for logs: source, triangle/vertex/material/light/camera/texture/warning counts.
std::string describe(const Scene& scene);

}  // namespace spmmrt
