// Shared helpers of the perf tools: triangle meshes for benchmarks (glTF positions, synthetic
// bumpy sphere), the ray dump format, and a tiny JSON-ish timer.
#pragma once

#include <glm/glm.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "compat/compat.h"

namespace spmmrt {
struct Scene;
}

namespace spmmrt::perf {

struct TriMesh {
  std::string name;
  std::vector<glm::vec3> pos;
  std::vector<glm::uvec3> tri;
};

// The last component of a path (the name a benchmark reports for a scene file).
std::string file_name(const std::string& path);

// A loaded scene's triangles (world space) as a benchmark mesh of this name (moved out of the
// scene: pass a copy to keep it).
TriMesh tri_mesh_of(Scene scene, std::string name);

// All triangle primitives of a glTF file, in world space (node transforms applied), named by
// its file name. Throws spmmrt::InputError on failure.
TriMesh load_gltf_triangles(const std::string& path);

// Bumpy sphere on a ground quad: a UV sphere with nu x nv segments whose radius is modulated by
// a smooth sum of sines (so that neighbouring triangles are not coplanar), plus a 2-triangle
// ground plane below it. Triangles: 2 nu (nv - 1) + 2. Y is up.
TriMesh make_bumpy_sphere(int nu, int nv);

// ---- Ray dump format (little endian) ------------------------------------------------------
// Header (32 bytes): char magic[8] = "SPMMRAYS", uint32 version = 1, uint32 kind
// (RAYDUMP_CLOSEST = 0: closest-hit rays, RAYDUMP_OCCLUSION = 1: shadow/AO segments),
// uint64 count, uint64 reserved = 0; then count records of two float4:
//   (origin.x, origin.y, origin.z, tmin), (dir.x, dir.y, dir.z, tmax)
// which is also the in-memory layout of the ray buffers the trace kernels read.
enum RayDumpKind : uint32_t { RAYDUMP_CLOSEST = 0, RAYDUMP_OCCLUSION = 1 };
struct RayDump {
  uint32_t kind = RAYDUMP_CLOSEST;
  std::vector<float4> rays;  // 2 per ray
  size_t count() const { return rays.size() / 2; }
};
void write_ray_dump(const std::string& path, const RayDump& d);
RayDump read_ray_dump(const std::string& path);  // throws spmmrt::InputError

double now_ms();

}  // namespace spmmrt::perf
