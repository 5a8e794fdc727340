#include "perf_util.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>

#include "scene/scene.h"

namespace spmmrt::perf {

double now_ms() {
  using namespace std::chrono;
  return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}


std::string file_name(const std::string& path) { return path.substr(path.find_last_of('/') + 1); }

TriMesh tri_mesh_of(Scene scene, std::string name) {
  TriMesh out;
  out.name = std::move(name);
  out.pos = std::move(scene.positions);
  out.tri = std::move(scene.triangles);
  return out;
}

TriMesh load_gltf_triangles(const std::string& path) {
  // The product's loader (host/scene): same validation, transforms and primitive modes.
  return tri_mesh_of(load_gltf(path, LoadOptions{false}), file_name(path));
}

TriMesh make_bumpy_sphere(int nu, int nv) {
  TriMesh m;
  m.name = "bumpy_sphere_" + std::to_string(2 * nu * (nv - 1) + 2);
  const double pi = 3.14159265358979323846;
  auto P = [&](double th, double ph) {
    double r = 1.0 + 0.03 * std::sin(23 * th) * std::sin(17 * ph) + 0.01 * std::sin(71 * th + 53 * ph);
    return glm::vec3(float(r * std::sin(th) * std::cos(ph)), float(r * std::cos(th)),
                     float(r * std::sin(th) * std::sin(ph)));
  };
  m.pos.push_back(P(0, 0));
  for (int j = 1; j < nv; ++j)
    for (int i = 0; i < nu; ++i) m.pos.push_back(P(pi * j / nv, 2 * pi * i / nu));
  uint32_t south = uint32_t(m.pos.size());
  m.pos.push_back(P(pi, 0));
  auto id = [nu](int ring, int i) { return uint32_t(1 + (ring - 1) * nu + (i % nu)); };
  for (int i = 0; i < nu; ++i) m.tri.push_back({0u, id(1, i + 1), id(1, i)});
  for (int j = 1; j < nv - 1; ++j)
    for (int i = 0; i < nu; ++i) {
      m.tri.push_back({id(j, i), id(j, i + 1), id(j + 1, i + 1)});
      m.tri.push_back({id(j, i), id(j + 1, i + 1), id(j + 1, i)});
    }
  for (int i = 0; i < nu; ++i) m.tri.push_back({id(nv - 1, i), id(nv - 1, i + 1), south});
  uint32_t g = uint32_t(m.pos.size());
  const float y = -1.05f, s = 1.6f;
  m.pos.push_back({-s, y, -s});
  m.pos.push_back({s, y, -s});
  m.pos.push_back({s, y, s});
  m.pos.push_back({-s, y, s});
  m.tri.push_back({g, g + 2, g + 1});
  m.tri.push_back({g, g + 3, g + 2});
  return m;
}

void write_ray_dump(const std::string& path, const RayDump& d) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open for writing");
  char magic[8] = {'S', 'P', 'M', 'M', 'R', 'A', 'Y', 'S'};
  uint32_t version = 1, kind = d.kind;
  uint64_t count = d.count(), reserved = 0;
  f.write(magic, 8);
  f.write(reinterpret_cast<const char*>(&version), 4);
  f.write(reinterpret_cast<const char*>(&kind), 4);
  f.write(reinterpret_cast<const char*>(&count), 8);
  f.write(reinterpret_cast<const char*>(&reserved), 8);
  f.write(reinterpret_cast<const char*>(d.rays.data()), std::streamsize(d.rays.size() * sizeof(float4)));
  if (!f) throw InputError(path + ": write failed");
}

RayDump read_ray_dump(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open ray dump");
  char magic[8];
  uint32_t version = 0, kind = 0;
  uint64_t count = 0, reserved = 0;
  f.read(magic, 8);
  f.read(reinterpret_cast<char*>(&version), 4);
  f.read(reinterpret_cast<char*>(&kind), 4);
  f.read(reinterpret_cast<char*>(&count), 8);
  f.read(reinterpret_cast<char*>(&reserved), 8);
  if (!f || std::memcmp(magic, "SPMMRAYS", 8) != 0) throw InputError(path + ": header: bad magic");
  if (version != 1) throw InputError(path + ": header: unsupported version " + std::to_string(version));
  if (kind > 1) throw InputError(path + ": header: kind " + std::to_string(kind) + " is not 0 or 1");
  if (count > (uint64_t(1) << 32)) throw InputError(path + ": header: count too large");
  RayDump d;
  d.kind = kind;
  d.rays.resize(size_t(count) * 2);
  f.read(reinterpret_cast<char*>(d.rays.data()), std::streamsize(d.rays.size() * sizeof(float4)));
  if (!f) throw InputError(path + ": rays: file shorter than count " + std::to_string(count));
  return d;
}

}  // namespace spmmrt::perf
