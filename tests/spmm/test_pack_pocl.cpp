// Device check of kernels/spmm/eval.h on PoCL: tests/spmm/spmm_probe.cl through BUFFERS and
// through IMAGES, each against the host double evaluation of the same headers over the same
// packed tables, and against each other. Uses cl::Program directly (no device layer).
#define SPMM_REAL double
#include <gtest/gtest.h>

#include <CL/opencl.hpp>
#include <cmath>
#include <chrono>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "spmm/eval.h"
#include "spmm/pack.h"

namespace oracle {
using namespace spmmrt::spmm;
Material make_material(uint32_t w, uint32_t h, uint32_t nclusters, uint32_t npca, uint32_t maxf,
                       const std::vector<uint32_t>& unused, uint32_t seed, bool rgb = true);
}  // namespace oracle

using namespace spmmrt::spmm;

namespace {

struct Cl {
  cl::Context ctx;
  cl::Device dev;
  cl::CommandQueue queue;
  bool ok = false;
  Cl() {
    std::vector<cl::Platform> ps;
    cl::Platform::get(&ps);
    for (auto& p : ps) {
      std::vector<cl::Device> ds;
      p.getDevices(CL_DEVICE_TYPE_ALL, &ds);
      if (!ds.empty()) {
        dev = ds[0];
        ctx = cl::Context(dev);
        queue = cl::CommandQueue(ctx, dev);
        ok = true;
        return;
      }
    }
  }
};

Cl& cl_env() {
  static Cl c;
  return c;
}

std::string read_file(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

cl::Program build(const std::string& defines) {
  Cl& c = cl_env();
  std::string src = read_file(std::string(SPMMRT_SOURCE_DIR) + "/tests/spmm/spmm_probe.cl");
  cl::Program prog(c.ctx, src);
  std::string opts = "-I " + std::string(SPMMRT_SOURCE_DIR) + "/kernels " + defines;
  try {
    prog.build({c.dev}, opts.c_str());
  } catch (const cl::Error&) {
    ADD_FAILURE() << "build failed (" << defines << "):\n" << prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(c.dev);
    throw;
  }
  return prog;
}

struct Query { float4 q0, wi, wo; };

// Binds descriptor + 9 tables as arguments 0..9 of k; returns the memory objects to keep alive.
std::vector<cl::Memory> bind_tables(cl::Kernel& k, const PackedSpmm& P, bool images) {
  Cl& c = cl_env();
  std::vector<cl::Memory> keep;
  cl::Buffer desc(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, P.descs.size() * sizeof(DevSpmmDesc),
                  const_cast<DevSpmmDesc*>(P.descs.data()));
  k.setArg(0, desc);
  keep.push_back(desc);
  for (uint32_t t = 0; t < kNumTables; ++t) {
    const PackedTable& tb = P.tables[t];
    void* host = const_cast<uint8_t*>(tb.blob.data());
    if (images) {
      cl::Image2D img(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                      cl::ImageFormat(tb.cl_channel_order, tb.cl_channel_type), tb.image_width, tb.image_height, 0,
                      host);
      k.setArg(1 + t, img);
      keep.push_back(img);
    } else {
      cl::Buffer b(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, tb.blob.size(), host);
      k.setArg(1 + t, b);
      keep.push_back(b);
    }
  }
  return keep;
}

std::vector<float4> run(const PackedSpmm& P, bool images, const std::vector<Query>& qs, uint32_t npca,
                        int residual, uint32_t mode, const std::string& extra = "", int npca_max = 4) {
  Cl& c = cl_env();
  cl::Program prog = build(std::string("-DSPMM_USE_IMAGES=") + (images ? "1" : "0") + " -DSPMM_NPCA=" + std::to_string(npca_max) + " " + extra);
  cl::Kernel k(prog, "spmm_probe");
  std::vector<cl::Memory> keep = bind_tables(k, P, images);
  cl::Buffer qb(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, qs.size() * sizeof(Query),
                const_cast<Query*>(qs.data()));
  cl::Buffer ob(c.ctx, CL_MEM_WRITE_ONLY, qs.size() * sizeof(float4));
  k.setArg(10, qb);
  k.setArg(11, cl_uint(qs.size()));
  k.setArg(12, cl_uint(npca));
  k.setArg(13, cl_int(residual));
  k.setArg(14, cl_uint(mode));
  k.setArg(15, ob);
  c.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(qs.size()), cl::NullRange);
  std::vector<float4> out(qs.size());
  c.queue.enqueueReadBuffer(ob, CL_TRUE, 0, out.size() * sizeof(float4), out.data());
  return out;
}

std::vector<Query> make_queries(uint32_t nmat, int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(0, 1);
  std::vector<Query> qs;
  for (int i = 0; i < n; ++i) {
    auto dir = [&]() {
      float z = U(rng), phi = 6.2831853f * U(rng), s = std::sqrt(std::max(0.f, 1 - z * z));
      return make_float4(s * std::cos(phi), s * std::sin(phi), z, 0);
    };
    Query q{make_float4(float(rng() % nmat), 2 * U(rng) - 0.5f, 2 * U(rng), 1.3f), dir(), dir()};
    qs.push_back(q);
  }
  return qs;
}

V3 host_eval(const PackedSpmm& P, const Query& q, uint32_t npca, int residual) {
  SpmmTables tab = host_tables(P);
  return spmm_eval(tab, &P.descs[uint32_t(q.q0.x)], q.q0.y, q.q0.z, q.q0.w, v3(q.wi.x, q.wi.y, q.wi.z),
                   v3(q.wo.x, q.wo.y, q.wo.z), npca, residual);
}

class SpmmDevice : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!cl_env().ok) GTEST_SKIP() << "no OpenCL device";
  }
};

}  // namespace

TEST_F(SpmmDevice, BuffersAndImagesMatchHostDouble) {
  Material a = oracle::make_material(16, 12, 4, 4, 4, {2}, 51);
  Material b = oracle::make_material(9, 9, 3, 2, 3, {}, 52, false);
  std::vector<Query> qs = make_queries(2, 4096, 9);
  for (int residual = 0; residual <= 1; ++residual) {
    PackOptions ob, oi;
    ob.residual = oi.residual = residual;
    oi.images = true;
    PackedSpmm PB = pack_materials({&a, &b}, ob), PI = pack_materials({&a, &b}, oi);
    auto rb = run(PB, false, qs, 4, residual, 0), ri = run(PI, true, qs, 4, residual, 0);
    auto rs = run(PB, false, qs, 4, residual, 1);
    double worst_b = 0, worst_i = 0, worst_bi = 0;
    for (size_t i = 0; i < qs.size(); ++i) {
      V3 h = host_eval(PB, qs[i], 4, residual);
      double mag = 1 + std::fabs(h.x) + std::fabs(h.y) + std::fabs(h.z);
      // Float device vs double host: BRDF evaluation in float (relative ~1e-6) and slot weights
      // from float records: 1e-4 relative to the value's magnitude.
      double eb = std::max({std::fabs(rb[i].x - h.x), std::fabs(rb[i].y - h.y), std::fabs(rb[i].z - h.z)}) / mag;
      double ei = std::max({std::fabs(ri[i].x - h.x), std::fabs(ri[i].y - h.y), std::fabs(ri[i].z - h.z)}) / mag;
      double ebi = std::max({std::fabs(rb[i].x - ri[i].x), std::fabs(rb[i].y - ri[i].y), std::fabs(rb[i].z - ri[i].z)}) / mag;
      worst_b = std::max(worst_b, eb);
      worst_i = std::max(worst_i, ei);
      worst_bi = std::max(worst_bi, ebi);
      ASSERT_LT(eb, 1e-4) << "buffers, query " << i;
      ASSERT_LT(ei, 1e-4) << "images, query " << i;
      ASSERT_LT(ebi, 1e-6) << "buffers vs images, query " << i;  // same float arithmetic
      ASSERT_EQ(rs[i].x, rb[i].x) << "split evaluation differs, query " << i;
    }
    std::printf("[ measured ] residual %d: max rel. error buffers %.2e, images %.2e, buffers vs images %.2e\n",
                residual, worst_b, worst_i, worst_bi);
  }
}

TEST_F(SpmmDevice, HemicubeAndVariantsCompile) {
  Material a = oracle::make_material(8, 8, 3, 4, 3, {}, 53);
  std::vector<Query> qs = make_queries(1, 2048, 10);
  PackOptions o;
  o.hemicube = true;
  PackedSpmm P = pack_materials({&a}, o);
  auto r = run(P, false, qs, 4, 1, 0);
  int mismatch = 0;
  for (size_t i = 0; i < qs.size(); ++i) {
    V3 h = host_eval(P, qs[i], 4, 1);
    double mag = 1 + std::fabs(h.x);
    // A direction on a cell boundary may pick the neighbouring cell in float: rare.
    if (std::fabs(r[i].x - h.x) / mag > 1e-4) ++mismatch;
  }
  EXPECT_LT(mismatch, int(qs.size() / 100));
  // Variants the render can reach: no residual, npca 0 and 8, images with npca 0.
  PackedSpmm P0 = pack_materials({&a}, PackOptions{});
  auto r0 = run(P0, false, qs, 4, 1, 0, "", 0);
  auto rn = run(P0, false, qs, 0, 1, 0);  // runtime npca 0 equals compile-time npca 0
  for (size_t i = 0; i < qs.size(); ++i) ASSERT_NEAR(r0[i].x, rn[i].x, 1e-6 * (1 + std::fabs(rn[i].x)));
  auto rr = run(P0, false, qs, 4, 1, 0, "-DSPMM_RESIDUAL=0");
  auto rf = run(P0, false, qs, 4, 0, 0);
  for (size_t i = 0; i < qs.size(); ++i) ASSERT_NEAR(rr[i].x, rf[i].x, 1e-6 * (1 + std::fabs(rf[i].x)));
  PackOptions oi;
  oi.images = true;
  oi.npca = 8;
  EXPECT_NO_THROW(run(pack_materials({&a}, oi), true, qs, 8, 1, 0, "", 8));
}

namespace {
double time_kernel(cl::Kernel& k, size_t n, int reps) {
  Cl& c = cl_env();
  c.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(n), cl::NDRange(64));  // warm-up
  c.queue.finish();
  auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < reps; ++r) c.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(n), cl::NDRange(64));
  c.queue.finish();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
}

// spmm_slot_probe (mode 0 grid, 1 hemicube) of `prog` over `dirs` with P's tables.
struct SlotOut {
  std::vector<float4> w;
  std::vector<uint4> id;
};
SlotOut run_slot_probe(const cl::Program& prog, const PackedSpmm& P, bool images, const std::vector<float4>& dirs,
                       uint32_t mode) {
  Cl& c = cl_env();
  const size_t n = dirs.size();
  cl::Kernel k(prog, "spmm_slot_probe");
  auto keep = bind_tables(k, P, images);
  cl::Buffer db(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(float4), const_cast<float4*>(dirs.data()));
  cl::Buffer wb(c.ctx, CL_MEM_WRITE_ONLY, n * sizeof(float4)), ib(c.ctx, CL_MEM_WRITE_ONLY, n * sizeof(uint4));
  k.setArg(10, db);
  k.setArg(11, cl_uint(n));
  k.setArg(12, cl_uint(mode));
  k.setArg(13, wb);
  k.setArg(14, ib);
  c.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(n), cl::NullRange);
  SlotOut o{std::vector<float4>(n), std::vector<uint4>(n)};
  c.queue.enqueueReadBuffer(wb, CL_TRUE, 0, n * sizeof(float4), o.w.data());
  c.queue.enqueueReadBuffer(ib, CL_TRUE, 0, n * sizeof(uint4), o.id.data());
  return o;
}
}  // namespace

// Slot weights on the device (grid and hemicube) vs the host double lookup over the same tables.
TEST_F(SpmmDevice, SlotWeightsGridAndHemicube) {
  Material a = oracle::make_material(2, 2, 1, 1, 1, {}, 54);
  PackOptions o;
  o.hemicube = true;
  PackedSpmm P = pack_materials({&a}, o);
  const size_t n = 1 << 16;
  std::vector<Query> qs = make_queries(1, int(n), 11);
  std::vector<float4> dirs(n);
  for (size_t i = 0; i < n; ++i) dirs[i] = qs[i].wi;
  for (int images = 0; images <= 1; ++images) {
    PackOptions oo = o;
    oo.images = images;
    PackedSpmm PP = pack_materials({&a}, oo);
    cl::Program prog = build(std::string("-DSPMM_USE_IMAGES=") + (images ? "1" : "0"));
    SpmmTables tab = host_tables(P);
    for (uint32_t mode = 0; mode < 2; ++mode) {
      const SlotOut out = run_slot_probe(prog, PP, images, dirs, mode);
      const std::vector<float4>& w = out.w;
      const std::vector<uint4>& id = out.id;
      size_t bad = 0;
      double worst = 0;
      for (size_t i = 0; i < n; ++i) {
        uint hid[3];
        real hw[3];
        V3 d = v3(dirs[i].x, dirs[i].y, dirs[i].z);
        if (mode == 0) slot_weights_grid(tab, &P.descs[0], d, hid, hw);
        else slot_weights_hemicube(tab, &P.descs[0], d, hid, hw);
        std::map<uint32_t, double> a1, a2;
        a1[id[i].x] += w[i].x; a1[id[i].y] += w[i].y; a1[id[i].z] += w[i].z;
        a2[hid[0]] += hw[0]; a2[hid[1]] += hw[1]; a2[hid[2]] += hw[2];
        double e = 0;
        for (auto [s, x] : a1) e += std::fabs(x - a2[s]);
        for (auto [s, x] : a2) if (!a1.count(s)) e += std::fabs(x);
        if (mode == 0) worst = std::max(worst, e);
        if (e > 1e-4) ++bad;
      }
      if (mode == 0) {
        EXPECT_LT(worst, 1e-4) << "grid: float device vs double host";
      } else {
        EXPECT_LT(bad, n / 200) << "hemicube: only cell-boundary flips may differ";
      }
      std::printf("[ measured ] %s %s: %zu of %zu differ > 1e-4 (max grid diff %.2e)\n", images ? "images" : "buffers",
                  mode ? "hemicube" : "grid", bad, n, worst);
    }
  }
}

// Throughput on this device. Disabled because it is a measurement, not a test: it prints
// evaluations per second and asserts nothing (timings are never assertions here). Run with
// --gtest_also_run_disabled_tests.
TEST_F(SpmmDevice, DISABLED_Throughput) {
  Material a = oracle::make_material(256, 256, 32, 4, 6, {}, 55);
  const size_t n = 1 << 18;
  std::vector<Query> qs = make_queries(1, int(n), 12);
  std::vector<float4> dirs(n);
  for (size_t i = 0; i < n; ++i) dirs[i] = qs[i].wi;
  Cl& c = cl_env();
  cl::Buffer db(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(float4), dirs.data());
  cl::Buffer qb(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(Query), qs.data());
  cl::Buffer wb(c.ctx, CL_MEM_READ_WRITE, n * sizeof(float4)), ib(c.ctx, CL_MEM_READ_WRITE, n * sizeof(uint4));
  for (int images = 0; images <= 1; ++images) {
    PackOptions o;
    o.hemicube = true;
    o.images = images;
    PackedSpmm P = pack_materials({&a}, o);
    cl::Program prog = build(std::string("-DSPMM_USE_IMAGES=") + (images ? "1" : "0"));
    {
      cl::Kernel k(prog, "spmm_slot_probe");
      auto keep = bind_tables(k, P, images);
      k.setArg(10, db); k.setArg(11, cl_uint(n)); k.setArg(13, wb); k.setArg(14, ib);
      for (uint32_t mode = 0; mode < 2; ++mode) {
        k.setArg(12, cl_uint(mode));
        double t = time_kernel(k, n, 5);
        std::printf("[ measured ] %s slot weights %s: %.1f M directions/s\n", images ? "images " : "buffers",
                    mode ? "hemicube" : "grid    ", n / t * 1e-6);
      }
    }
    struct Cfg { const char* name; bool hemi; uint32_t npca; int residual; };
    for (Cfg cfg : {Cfg{"no residual", false, 0, 0}, Cfg{"npca 0, grid", false, 0, 1}, Cfg{"npca 4, grid", false, 4, 1},
                    Cfg{"npca 4, hemicube", true, 4, 1}}) {
      PackOptions oo = o;
      oo.hemicube = cfg.hemi;
      PackedSpmm PP = pack_materials({&a}, oo);
      cl::Kernel k(prog, "spmm_probe");
      auto keep = bind_tables(k, PP, images);
      k.setArg(10, qb); k.setArg(11, cl_uint(n)); k.setArg(12, cl_uint(cfg.npca)); k.setArg(13, cl_int(cfg.residual));
      k.setArg(14, cl_uint(0)); k.setArg(15, wb);
      double t = time_kernel(k, n, 3);
      std::printf("[ measured ] %s full BTF (%.1f functions/texel) %-17s: %.2f M evaluations/s\n",
                  images ? "images " : "buffers", 3.5, cfg.name, n / t * 1e-6);
    }
  }
}

// The radial hull projection's shortcut (slots.h: the loop over the hull edges skipped within
// desc.hull_inner_r2 of the centre) changes no result: the grid and hemicube lookups built with
// and without it (-DSPMM_NO_HULL_SHORTCUT=1) give bit-identical ids and weights on the device,
// on random directions and on a dense band around the shortcut's radius (theta 70-80 deg).
TEST_F(SpmmDevice, SlotHullShortcutIsBitIdentical) {
  Material a = oracle::make_material(2, 2, 1, 1, 1, {}, 54);
  PackOptions o;
  o.hemicube = true;
  o.hemicube_exact = true;
  PackedSpmm P = pack_materials({&a}, o);
  ASSERT_GT(P.descs[0].hull_inner_r2, 0.f);
  std::vector<float4> dirs;
  for (const Query& q : make_queries(1, 1 << 15, 13)) dirs.push_back(q.wi);
  for (int i = 0; i < (1 << 15); ++i) {
    const double th = (70.0 + 10.0 * (i % 1024) / 1024.0) * M_PI / 180, ph = 2 * M_PI * (i / 1024) / 32.0 + 1e-3 * i;
    dirs.push_back(make_float4(float(std::sin(th) * std::cos(ph)), float(std::sin(th) * std::sin(ph)),
                               float(std::cos(th)), 0.f));
  }
  const size_t n = dirs.size();
  std::vector<float4> w[2][2];
  std::vector<uint4> id[2][2];
  for (int off = 0; off <= 1; ++off) {
    cl::Program prog = build(std::string("-DSPMM_USE_IMAGES=0 -DSPMM_NO_HULL_SHORTCUT=") + (off ? "1" : "0"));
    for (uint32_t mode = 0; mode < 2; ++mode) {
      SlotOut o = run_slot_probe(prog, P, false, dirs, mode);
      w[off][mode] = std::move(o.w);
      id[off][mode] = std::move(o.id);
    }
  }
  for (uint32_t mode = 0; mode < 2; ++mode) {
    size_t differ = 0;
    for (size_t i = 0; i < n; ++i)
      differ += std::memcmp(&w[0][mode][i], &w[1][mode][i], sizeof(float4)) != 0 ||
                std::memcmp(&id[0][mode][i], &id[1][mode][i], sizeof(uint4)) != 0;
    EXPECT_EQ(differ, 0u) << (mode ? "hemicube" : "grid");
  }
}
