// The traversal header compiled as OpenCL C and run on the OpenCL device (PoCL in CI), against
// host brute force with the same watertight test. Proves geom/bvh.h is valid OpenCL C 1.2.
#include <gtest/gtest.h>

#include <CL/opencl.hpp>

#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "bvh/bvh.h"
#include "cl/device.h"
#include "bvh_test_util.h"

using namespace bvhtest;

namespace {

struct Cl {
  cl::Context ctx;
  cl::Device dev;
  cl::CommandQueue q;
  cl::Program prog;
};

bool make_cl(Cl* c, std::string* why, const char* extra_opts = "") {
  std::vector<cl::Platform> plats;
  cl::Platform::get(&plats);
  for (auto& p : plats) {
    std::vector<cl::Device> devs;
    try {
      p.getDevices(CL_DEVICE_TYPE_ALL, &devs);
    } catch (const cl::Error&) {
      continue;
    }
    if (devs.empty()) continue;
    c->dev = devs[0];
    c->ctx = cl::Context(c->dev);
    c->q = cl::CommandQueue(c->ctx, c->dev);
    std::ifstream f(SPMMRT_SOURCE_DIR "/kernels/geom/trace.cl");
    std::stringstream ss;
    ss << f.rdbuf();
    c->prog = cl::Program(c->ctx, ss.str());
    std::string opts = std::string("-cl-std=CL1.2 -I " SPMMRT_SOURCE_DIR "/kernels ") + extra_opts;
    try {
      c->prog.build({c->dev}, opts.c_str());
    } catch (const cl::Error&) {
      *why = "build log:\n" + c->prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(c->dev);
      return false;
    }
    return true;
  }
  *why = "no OpenCL device";
  return false;
}

std::vector<float4> pack(const std::vector<Ray>& rays) {
  std::vector<float4> out;
  for (const Ray& r : rays) {
    out.push_back(make_float4(r.o.x, r.o.y, r.o.z, r.tmin));
    out.push_back(make_float4(r.d.x, r.d.y, r.d.z, r.tmax));
  }
  return out;
}

}  // namespace

// A layout, and whether the kernels are built with -DSPMM_PORTABLE_BITS: the Wide8 traversal's
// lane masks then take the OR-tree and clz path of GPU drivers instead of PoCL's movmsk / tzcnt
// builtins, so that path is run in CI too; and with -DSPMM_PREFETCH_NODES=1 (the CPU policy's
// traversal for large scenes), which must not change a hit; and with the CPU policy's launch
// shape (work-groups of one work-item tracing kCpuTraceItemsPerWorkItem rays, -DSPMM_RAYS_PER_ITEM)
// or an odd one, whose last work-item gets fewer rays: every ray traced once, by the same code.
struct PoclCase {
  spmmrt::BvhLayout layout;
  bool portable_bits;
  bool prefetch = false;
  size_t per_item = 1, local = 0;  // rays per work-item; work-group size (0: the driver's)
};

class BvhPocl : public ::testing::TestWithParam<PoclCase> {};

TEST_P(BvhPocl, DeviceTraversalMatchesBruteForce) {
  const bool wide = GetParam().layout == spmmrt::BvhLayout::Wide8;
  const std::string pre = wide ? "trace8_" : "trace_";
  Cl c;
  std::string why;
  const std::string cl_opts = std::string(GetParam().portable_bits ? "-DSPMM_PORTABLE_BITS " : "") +
                              (GetParam().prefetch ? "-DSPMM_PREFETCH_NODES=1 " : "") + "-DSPMM_RAYS_PER_ITEM=" +
                              std::to_string(GetParam().per_item) + "u";
  // The launch: ceil(n / per_item) work-items, rounded up to whole work-groups.
  auto launch = [&](cl::Kernel& k, cl_uint n) {
    const size_t items = (n + GetParam().per_item - 1) / GetParam().per_item, l = GetParam().local;
    c.q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(l ? (items + l - 1) / l * l : items),
                             l ? cl::NDRange(l) : cl::NullRange);
  };
  ASSERT_TRUE(make_cl(&c, &why, cl_opts.c_str())) << why;
  std::mt19937 rng(21);
  Mesh m = make_soup(1500, rng, 1.f, 0.2f);
  append(m, make_uv_sphere(40, 20, 0.6f));
  append(m, make_grid(16, 2.f, glm::vec3(-1, -1, -1)));
  spmmrt::BvhBuildOptions opts;
  opts.layout = GetParam().layout;
  spmmrt::BvhData b = spmmrt::build_bvh(m.pos, m.tri, opts);
  std::vector<Ray> rays = random_rays(m, 4000, rng);
  // Axis-parallel rays onto grid vertices (shared edges and vertices, +-0 components).
  for (int i = 0; i < 200; ++i) {
    float x = -1.f + 2.f * float(1 + i % 15) / 16.f, y = -1.f + 2.f * float(1 + (i / 15) % 15) / 16.f;
    rays.push_back(ray_make(v3(x, y, 3), v3(i & 1 ? -0.f : 0.f, 0, -1), 0, INFINITY));
  }
  const cl_uint n = cl_uint(rays.size());
  std::vector<float4> rb = pack(rays);
  cl::Buffer dn = wide ? cl::Buffer(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                    b.nodes8.size() * sizeof(BvhNode8), b.nodes8.data())
                       : cl::Buffer(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                    b.nodes.size() * sizeof(BvhNode2), b.nodes.data());
  cl::Buffer dt(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, b.device_tris_bytes(),
                const_cast<void*>(b.device_tris()));
  cl::Buffer dr(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, rb.size() * sizeof(float4), rb.data());
  cl::Buffer dh(c.ctx, CL_MEM_WRITE_ONLY, n * sizeof(float4));
  cl::Buffer df(c.ctx, CL_MEM_WRITE_ONLY, n * sizeof(cl_uint));
  cl::Kernel kc(c.prog, (pre + "closest").c_str());
  kc.setArg(0, dn); kc.setArg(1, dt); kc.setArg(2, dr); kc.setArg(3, dh); kc.setArg(4, df);
  kc.setArg(5, n);
  // Outputs preset to a pattern no traversal writes, so that a ray left out shows.
  const std::vector<float4> unset_hits(n, make_float4(-7.f, -7.f, -7.f, -7.f));
  const std::vector<cl_uint> unset_flags(n, 0xdeadbeefu);
  c.q.enqueueWriteBuffer(dh, CL_TRUE, 0, n * sizeof(float4), unset_hits.data());
  c.q.enqueueWriteBuffer(df, CL_TRUE, 0, n * sizeof(cl_uint), unset_flags.data());
  launch(kc, n);
  std::vector<float4> hits(n);
  std::vector<cl_uint> flags(n);
  c.q.enqueueReadBuffer(dh, CL_TRUE, 0, n * sizeof(float4), hits.data());
  c.q.enqueueReadBuffer(df, CL_TRUE, 0, n * sizeof(cl_uint), flags.data());

  int bad = 0, nhit = 0;
  for (cl_uint i = 0; i < n; ++i) {
    Hit ref = brute_closest(m, rays[i]);
    uint32_t prim;
    std::memcpy(&prim, &hits[i].w, 4);
    EXPECT_EQ(flags[i] & BVH_STACK_OVERFLOW, 0u);
    bool ok = (prim == HIT_NONE) == (ref.prim == HIT_NONE) && (flags[i] & 1) == (ref.prim != HIT_NONE);
    if (ok && ref.prim != HIT_NONE) {
      ++nhit;
      // The device evaluates the same float expressions with contraction off (Wide8: four
      // triangles at a time in float4, bvh_tri4_test): exact t, and exact u, v for the same prim.
      ok = hits[i].x == ref.t && (prim == ref.prim || tri_hits_at(m, prim, rays[i], hits[i].x));
      if (ok && prim == ref.prim) ok = hits[i].y == ref.u && hits[i].z == ref.v;
    }
    if (!ok && ++bad <= 5)
      ADD_FAILURE() << "ray " << i << " device prim " << prim << " t " << hits[i].x << " vs brute "
                    << ref.prim << " t " << ref.t;
  }
  EXPECT_EQ(bad, 0);
  EXPECT_GT(nhit, 2000);

  // Occlusion for segments ending just before the closest hit (expect brute force's answer).
  std::vector<Ray> seg = rays;
  for (cl_uint i = 0; i < n; ++i) {
    Hit ref = brute_closest(m, rays[i]);
    if (ref.prim != HIT_NONE) seg[i].tmax = (i & 1) ? ref.t * 0.999f : ref.t * 1.001f;
  }
  rb = pack(seg);
  c.q.enqueueWriteBuffer(dr, CL_TRUE, 0, rb.size() * sizeof(float4), rb.data());
  cl::Kernel ko(c.prog, (pre + "occluded").c_str());
  ko.setArg(0, dn); ko.setArg(1, dt); ko.setArg(2, dr); ko.setArg(3, df); ko.setArg(4, n);
  c.q.enqueueWriteBuffer(df, CL_TRUE, 0, n * sizeof(cl_uint), unset_flags.data());
  launch(ko, n);
  c.q.enqueueReadBuffer(df, CL_TRUE, 0, n * sizeof(cl_uint), flags.data());
  int occ_bad = 0;
  for (cl_uint i = 0; i < n; ++i)
    if (flags[i] > 1u || int(flags[i] & 1) != brute_occluded(m, seg[i])) ++occ_bad;
  EXPECT_EQ(occ_bad, 0);
}

INSTANTIATE_TEST_SUITE_P(Layouts, BvhPocl,
                         ::testing::Values(PoclCase{spmmrt::BvhLayout::Bvh2, false},
                                           PoclCase{spmmrt::BvhLayout::Wide8, false},
                                           PoclCase{spmmrt::BvhLayout::Wide8, true},
                                           PoclCase{spmmrt::BvhLayout::Wide8, false, true},
                                           PoclCase{spmmrt::BvhLayout::Wide8, false, false,
                                                    spmmrt::clx::kCpuTraceItemsPerWorkItem, 1},
                                           PoclCase{spmmrt::BvhLayout::Bvh2, false, false, 7, 4}),
                         [](const ::testing::TestParamInfo<PoclCase>& i) {
                           if (i.param.per_item > 1)
                             return std::string(i.param.layout == spmmrt::BvhLayout::Bvh2 ? "Bvh2" : "Wide8") +
                                    "RaysPerItem" + std::to_string(i.param.per_item);
                           if (i.param.layout == spmmrt::BvhLayout::Bvh2) return std::string("Bvh2");
                           if (i.param.prefetch) return std::string("Wide8Prefetch");
                           return std::string(i.param.portable_bits ? "Wide8PortableBits" : "Wide8");
                         });

// The lane-mask helpers of the Wide8 traversal against plain bit arithmetic, on all 256 masks
// of 8 lanes (and their low 4 lanes) plus single high bits for the lowest-bit scan, in both
// builds. And the path taken: on PoCL for an x86-64 CPU with AVX (the CI device), the default
// build must take the movmsk / tzcnt builtins (SPMM_X86_BITS), so that a PoCL without them
// shows here instead of only as slower traversal; -DSPMM_PORTABLE_BITS must not.
class BvhPoclBits : public ::testing::TestWithParam<bool> {};

TEST_P(BvhPoclBits, LaneMasksMatchBitArithmeticAndPathIsTheExpectedOne) {
  const bool portable = GetParam();
  Cl c;
  std::string why;
  ASSERT_TRUE(make_cl(&c, &why, portable ? "-DSPMM_PORTABLE_BITS" : "")) << why;
  std::vector<cl_uint> masks;
  for (cl_uint m = 0; m < 256; ++m) masks.push_back(m);
  for (int b = 8; b < 32; ++b) masks.push_back(cl_uint(1) << b | cl_uint(1) << 31);
  const cl_uint n = cl_uint(masks.size());
  cl::Buffer dm(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(cl_uint), masks.data());
  cl::Buffer dout(c.ctx, CL_MEM_WRITE_ONLY, 4 * n * sizeof(cl_uint));
  cl::Kernel k(c.prog, "trace8_lane_bits");
  k.setArg(0, dm);
  k.setArg(1, dout);
  k.setArg(2, n);
  c.q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(n), cl::NullRange);
  std::vector<cl_uint> out(4 * n);
  c.q.enqueueReadBuffer(dout, CL_TRUE, 0, out.size() * sizeof(cl_uint), out.data());
  for (cl_uint i = 0; i < n; ++i) {
    const cl_uint m = masks[i];
    cl_uint lowest = 32;
    for (cl_uint b = 0; b < 32; ++b)
      if (m >> b & 1u) {
        lowest = b;
        break;
      }
    EXPECT_EQ(out[4 * i], m & 0xffu) << "i8v_bits of mask " << m;
    EXPECT_EQ(out[4 * i + 1], m & 0xfu) << "i4_bits of mask " << m;
    EXPECT_EQ(out[4 * i + 2], lowest) << "bits_lowest of " << m;
    EXPECT_EQ(out[4 * i + 3], out[3]) << "one path per build";
  }
  const std::string platform = cl::Platform(c.dev.getInfo<CL_DEVICE_PLATFORM>()).getInfo<CL_PLATFORM_NAME>();
  bool x86_avx = false;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  x86_avx = __builtin_cpu_supports("avx");
#endif
  const bool pocl_cpu = platform.find("Portable Computing Language") != std::string::npos &&
                        (c.dev.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU) != 0;
  if (portable) {
    EXPECT_EQ(out[3], 0u) << "-DSPMM_PORTABLE_BITS must force the OR tree";
  } else if (pocl_cpu && x86_avx) {
    EXPECT_EQ(out[3], 1u) << "PoCL on this x86-64 AVX host should compile the movmsk / tzcnt builtins (SPMM_X86_BITS); "
                             "the kernels would run the slower portable path";
  }
}

INSTANTIATE_TEST_SUITE_P(Builds, BvhPoclBits, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) {
                           return std::string(i.param ? "PortableBits" : "Default");
                         });
