// Geometry at stiff inputs on PoCL: the traversal of kernels/geom/bvh.h (tests/bvh's probe
// kernels, built here) against the independent fp64 Moller-Trumbore brute force of
// tests/bvh/bvh_test_util.h: a scene offset by 1e5, 1e-6 triangles, zero-area and coplanar
// overlapping triangles, rays through vertices, along shared edges, in a triangle's plane, and
// axis-parallel rays with +-0 components. The host-float versions are in tests/bvh.
#include <gtest/gtest.h>

#include <CL/opencl.hpp>

#include <cstring>
#include <random>
#include <set>

#include "bvh/bvh.h"
#include "../bvh/bvh_test_util.h"
#include "num_util.h"

using namespace bvhtest;

namespace {

struct GeomCl {
  cl::Program prog;
  bool ok = false;
  std::string why;
};

GeomCl& geom_cl() {
  static GeomCl g = [] {
    GeomCl r;
    numtest::Cl& c = numtest::cl_env();
    if (!c.ok) {
      r.why = c.why;
      return r;
    }
    r.prog = cl::Program(c.ctx, numtest::read_text(std::string(SPMMRT_SOURCE_DIR) + "/kernels/geom/trace.cl"));
    std::string opts = std::string("-cl-std=CL1.2 -I ") + SPMMRT_SOURCE_DIR + "/kernels";
    try {
      r.prog.build({c.dev}, opts.c_str());
    } catch (const cl::Error&) {
      r.why = r.prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(c.dev);
      return r;
    }
    r.ok = true;
    return r;
  }();
  return g;
}

struct DevHit {
  float t;
  uint32_t prim;
  uint32_t flags;
};

std::vector<DevHit> trace_device(const spmmrt::BvhData& b, const std::vector<Ray>& rays) {
  numtest::Cl& c = numtest::cl_env();
  std::vector<float4> rb;
  for (const Ray& r : rays) {
    rb.push_back(make_float4(r.o.x, r.o.y, r.o.z, r.tmin));
    rb.push_back(make_float4(r.d.x, r.d.y, r.d.z, r.tmax));
  }
  const cl_uint n = cl_uint(rays.size());
  const bool wide = b.layout == spmmrt::BvhLayout::Wide8;
  cl::Buffer dn = wide ? cl::Buffer(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, b.nodes8.size() * sizeof(BvhNode8),
                                    const_cast<BvhNode8*>(b.nodes8.data()))
                       : cl::Buffer(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, b.nodes.size() * sizeof(BvhNode2),
                                    const_cast<BvhNode2*>(b.nodes.data()));
  cl::Buffer dt(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, b.device_tris_bytes(),
                const_cast<void*>(b.device_tris()));
  cl::Buffer dr(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, rb.size() * sizeof(float4), rb.data());
  cl::Buffer dh(c.ctx, CL_MEM_WRITE_ONLY, n * sizeof(float4)), df(c.ctx, CL_MEM_WRITE_ONLY, n * sizeof(cl_uint));
  cl::Kernel k(geom_cl().prog, wide ? "trace8_closest" : "trace_closest");
  k.setArg(0, dn); k.setArg(1, dt); k.setArg(2, dr); k.setArg(3, dh); k.setArg(4, df); k.setArg(5, n);
  c.q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(n), cl::NullRange);
  std::vector<float4> h = numtest::download<float4>(dh, n);
  std::vector<cl_uint> f = numtest::download<cl_uint>(df, n);
  std::vector<DevHit> out(n);
  for (cl_uint i = 0; i < n; ++i) {
    out[i].t = h[i].x;
    std::memcpy(&out[i].prim, &h[i].w, 4);
    out[i].flags = f[i];
  }
  return out;
}

struct GeomStats {
  size_t rays = 0, dev_hits = 0, mt_hits = 0, agree = 0, nonfinite = 0, overflow = 0;
  double worst_coord = 0;  // |t_dev - t_mt| |d| / max(1, |o|, |p|): error in units of the coordinates
};

// Agreement: same primitive, or both hit at the same t (coplanar duplicates, shared edges).
GeomStats compare(const Mesh& m, const std::vector<Ray>& rays, const std::vector<DevHit>& dh) {
  GeomStats s;
  s.rays = rays.size();
  for (size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    glm::dvec3 o(r.o.x, r.o.y, r.o.z), d(r.d.x, r.d.y, r.d.z);
    MtHit mt = mt_closest(m, o, d, double(r.tmin), double(r.tmax));
    const DevHit& h = dh[i];
    if (h.flags & BVH_STACK_OVERFLOW) ++s.overflow;
    if (h.prim != HIT_NONE && !std::isfinite(h.t)) ++s.nonfinite;
    if (h.prim != HIT_NONE) ++s.dev_hits;
    if (mt.prim != HIT_NONE) ++s.mt_hits;
    bool ok = h.prim == mt.prim;
    if (h.prim != HIT_NONE && mt.prim != HIT_NONE) {
      double scale = std::max({1.0, glm::length(o), glm::length(o + mt.t * d)});
      double e = std::fabs(double(h.t) - mt.t) * glm::length(d) / scale;
      if (!ok) ok = e < 1e-6 && tri_hits_at(m, h.prim, r, h.t);
      if (ok) s.worst_coord = std::max(s.worst_coord, e);  // t error where both found the same surface
    }
    if (ok) ++s.agree;
  }
  return s;
}

const char* g_layout = "Bvh2";
void report(const char* id, const char* what, const GeomStats& s, const std::string& extra, bool ok) {
  std::printf("[ geom ] | %s %s | %s | %zu rays | device hits %zu, fp64 MT hits %zu | agree %.4f | max coord. err %.1e%s | %s |\n",
              id, g_layout, what, s.rays, s.dev_hits, s.mt_hits, double(s.agree) / double(std::max<size_t>(1, s.rays)),
              s.worst_coord, extra.c_str(), ok ? "pass" : "FAIL");
  std::fflush(stdout);
}

}  // namespace

class GeomNumerics : public ::testing::TestWithParam<spmmrt::BvhLayout> {};

TEST_P(GeomNumerics, StiffGeometryOnPoclAgainstFp64) {
  if (!geom_cl().ok) GTEST_SKIP() << geom_cl().why;
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> U(0.f, 1.f);
  spmmrt::BvhBuildOptions opts;
  opts.layout = GetParam();
  g_layout = GetParam() == spmmrt::BvhLayout::Wide8 ? "Wide8" : "Bvh2";

  {  // G1: offset 1e5
    Mesh m = make_uv_sphere(64, 32, 100.f, glm::vec3(1e5f, -1e5f, 1e5f));
    append(m, make_grid(8, 400.f, glm::vec3(1e5f - 200.f, -1e5f - 200.f, 1e5f - 150.f)));
    spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
    std::vector<Ray> rays = random_rays(m, 3000, rng);
    GeomStats s = compare(m, rays, trace_device(b, rays));
    // Coordinates at 1e5 carry 1e5 * 6e-8 = 6e-3 of rounding: the bound is in units of them.
    bool ok = s.nonfinite == 0 && s.overflow == 0 && s.agree >= size_t(0.999 * s.rays) && s.worst_coord <= 1e-6;
    report("G1", "scene offset by 1e5 (sphere r 100 + grid)", s, "", ok);
    EXPECT_TRUE(ok);
  }
  {  // G2: 1e-6 triangles aimed at their centroids
    Mesh m = make_soup(600, rng, 1.f, 1e-6f);
    spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
    std::vector<Ray> rays;
    for (size_t i = 0; i < m.tri.size(); ++i) {
      glm::vec3 c = (m.pos[m.tri[i].x] + m.pos[m.tri[i].y] + m.pos[m.tri[i].z]) / 3.f;
      glm::vec3 o = glm::vec3(U(rng), U(rng), U(rng)) * 4.f - 2.f;
      rays.push_back(ray_make(to_v3(o), to_v3(c - o), 0, INFINITY));
    }
    GeomStats s = compare(m, rays, trace_device(b, rays));
    // The float ray direction c - o rounds by |o| eps ~ 2e-7, i.e. 20% of the triangle's size, so a
    // fraction of the rays lands near an edge where float and fp64 legitimately decide differently
    // (the fp64 oracle sees the same float ray): bound the hit counts and the agreement, not each ray.
    double dh_rel = std::fabs(double(s.dev_hits) - double(s.mt_hits)) / double(s.rays);
    bool ok = s.nonfinite == 0 && s.overflow == 0 && s.agree >= size_t(0.9 * s.rays) && dh_rel <= 0.01 &&
              s.dev_hits >= size_t(0.8 * s.rays) && s.worst_coord <= 1e-6;
    report("G2", "triangles of 1e-6, rays at centroids", s, "", ok);
    EXPECT_TRUE(ok);
  }
  {  // G3: zero-area triangles (collinear, repeated vertex, point) among real ones
    Mesh m = make_soup(300, rng, 1.f, 0.2f);
    uint32_t first = uint32_t(m.tri.size());
    std::uniform_int_distribution<int> D(-64, 64);
    std::vector<Ray> rays = random_rays(m, 1500, rng);
    for (int i = 0; i < 300; ++i) {
      glm::vec3 a(D(rng) / 64.f, D(rng) / 64.f, D(rng) / 64.f), d(D(rng) / 128.f, D(rng) / 128.f, D(rng) / 128.f);
      uint32_t base = uint32_t(m.pos.size());
      m.pos.push_back(a);
      m.pos.push_back(a + 2.f * d);
      m.pos.push_back(a + d);
      m.tri.push_back({base, base + 1, base + 2});
      m.tri.push_back({base, base, base + 1});
      m.tri.push_back({base + 2, base + 2, base + 2});
      glm::vec3 o(U(rng) * 3, U(rng) * 3, -2.f);
      rays.push_back(ray_make(to_v3(o), to_v3(a + d - o), 0, INFINITY));  // through the degenerate ones
    }
    spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
    std::vector<DevHit> dh = trace_device(b, rays);
    size_t degen_hits = 0;
    for (const DevHit& h : dh)
      if (h.prim != HIT_NONE && h.prim >= first) ++degen_hits;
    GeomStats s = compare(m, rays, dh);
    bool ok = degen_hits == 0 && s.nonfinite == 0 && s.agree >= size_t(0.999 * s.rays);
    report("G3", "zero-area triangles (collinear, repeated vertex, point)", s,
           ", zero-area hits " + std::to_string(degen_hits), ok);
    EXPECT_TRUE(ok);
  }
  {  // G4: coplanar overlapping triangles and an exact duplicate
    Mesh m;
    for (int i = 0; i < 300; ++i) {
      uint32_t base = uint32_t(m.pos.size());
      for (int k = 0; k < 3; ++k) m.pos.push_back(glm::vec3(U(rng), U(rng), 0.5f));
      m.tri.push_back({base, base + 1, base + 2});
    }
    uint32_t n = uint32_t(m.pos.size());
    m.pos.push_back({0, 0, 0.5f});
    m.pos.push_back({1, 0, 0.5f});
    m.pos.push_back({0, 1, 0.5f});
    m.tri.push_back({n, n + 1, n + 2});
    m.tri.push_back({n, n + 1, n + 2});
    spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
    std::vector<Ray> rays;
    for (int i = 0; i < 1500; ++i) {
      glm::vec3 o(U(rng) * 2 - 0.5f, U(rng) * 2 - 0.5f, 2.f), t(U(rng), U(rng), 0.5f);
      rays.push_back(ray_make(to_v3(o), to_v3(t - o), 0, INFINITY));
    }
    GeomStats s = compare(m, rays, trace_device(b, rays));
    bool ok = s.nonfinite == 0 && s.agree >= size_t(0.999 * s.rays) && s.worst_coord <= 1e-6;
    report("G4", "coplanar overlapping triangles + exact duplicate", s, "", ok);
    EXPECT_TRUE(ok);
  }
  {  // G5: through shared vertices and along shared edges of a closed sphere (watertight)
    Mesh m = make_uv_sphere(37, 19);
    spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
    std::set<std::pair<uint32_t, uint32_t>> edges;
    for (auto t : m.tri)
      for (int k = 0; k < 3; ++k) {
        uint32_t a = t[k], c = t[(k + 1) % 3];
        if (m.pos[a] != m.pos[c]) edges.insert({std::min(a, c), std::max(a, c)});
      }
    std::vector<Ray> rays;
    for (auto [a, c] : edges)
      for (float s : {0.f, 0.5f, U(rng)}) {
        glm::vec3 p = m.pos[a] + s * (m.pos[c] - m.pos[a]);
        glm::vec3 o = U(rng) < 0.5f ? glm::vec3(0.f) : 3.f * p + 0.2f * glm::vec3(U(rng), U(rng), U(rng));
        rays.push_back(ray_make(to_v3(o), to_v3(p - o), 0, INFINITY));
      }
    std::vector<DevHit> dh = trace_device(b, rays);
    size_t misses = 0;
    for (const DevHit& h : dh)
      if (h.prim == HIT_NONE) ++misses;
    GeomStats s = compare(m, rays, dh);
    // The fp64 Moller-Trumbore oracle is not watertight (it misses some vertex/edge rays through
    // cracks, and at a vertex through which it falls to the far side); the device traversal must
    // miss none, and agree with the oracle on >= 98% of the rays.
    bool ok = misses == 0 && s.nonfinite == 0 && s.worst_coord <= 1e-6 && s.agree >= size_t(0.98 * s.rays);
    report("G5", "through vertices and shared edges of a closed sphere", s,
           ", device misses " + std::to_string(misses) + " (watertight: 0); fp64 MT misses " +
               std::to_string(s.rays - s.mt_hits), ok);
    EXPECT_TRUE(ok);
  }
  {  // G6: rays lying in the plane of a grid, along its edges (parallel to the triangles)
    Mesh m = make_grid(16);
    spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
    std::vector<Ray> rays;
    for (int i = 1; i < 16; ++i) {
      float x = float(i) / 16;
      rays.push_back(ray_make(v3(x, -1, 0), v3(0, 1, 0), 0, INFINITY));   // along a grid line
      rays.push_back(ray_make(v3(-1, x, 0), v3(1, 0, 0), 0, INFINITY));
      rays.push_back(ray_make(v3(-1, -1 + x, 0), v3(1, 1, 0), 0, INFINITY));  // along diagonals
    }
    std::vector<DevHit> dh = trace_device(b, rays);
    size_t bad = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
      Hit hb = brute_closest(m, rays[i]);  // host float, the device's arithmetic
      if (dh[i].prim != hb.prim || (hb.prim != HIT_NONE && dh[i].t != hb.t)) ++bad;
      if (dh[i].prim != HIT_NONE && !std::isfinite(dh[i].t)) ++bad;
    }
    GeomStats s = compare(m, rays, dh);
    bool ok = bad == 0;
    report("G6", "rays in the triangles' plane along edges and diagonals", s,
           ", device != host float " + std::to_string(bad) + " (fp64 MT: det = 0, no hit)", ok);
    EXPECT_TRUE(ok);
  }
  {  // G7: axis-parallel rays with +-0 components onto interior grid vertices
    Mesh m = make_grid(16);
    append(m, make_grid(8, 1.f, glm::vec3(0, 0, -0.5f)));
    spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
    std::vector<Ray> rays;
    const float zs[2] = {0.0f, -0.0f};
    for (int i = 0; i < 400; ++i) {
      float x = float(1 + i % 15) / 16, y = float(1 + (i / 15) % 15) / 16;
      rays.push_back(ray_make(v3(x, y, 2), v3(zs[i & 1], zs[(i >> 1) & 1], -1), 0, INFINITY));
    }
    std::vector<DevHit> dh = trace_device(b, rays);
    size_t misses = 0, inexact = 0;
    for (const DevHit& h : dh) {
      if (h.prim == HIT_NONE) ++misses;
      else if (h.t != 2.0f) ++inexact;
    }
    GeomStats s = compare(m, rays, dh);
    bool ok = misses == 0 && inexact == 0 && s.nonfinite == 0;
    report("G7", "axis-parallel rays (+-0 components) onto grid vertices", s,
           ", misses " + std::to_string(misses) + ", t != 2 exactly " + std::to_string(inexact), ok);
    EXPECT_TRUE(ok);
  }
}

INSTANTIATE_TEST_SUITE_P(Layouts, GeomNumerics,
                         ::testing::Values(spmmrt::BvhLayout::Bvh2, spmmrt::BvhLayout::Wide8),
                         [](const ::testing::TestParamInfo<spmmrt::BvhLayout>& i) {
                           return i.param == spmmrt::BvhLayout::Wide8 ? "Wide8" : "Bvh2";
                         });
