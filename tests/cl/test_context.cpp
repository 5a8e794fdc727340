// Context (host/cl/device.h) on the real device (PoCL in CI): program builds and the program
// cache, build errors mapped to original file:line, named and profiled launches, the status
// buffer, buffer and image uploads.
//
// Oracles: values the kernels must produce by construction (3 v + 1, counts of work items,
// copied texels), the exact line numbers written into tests/cl/data/kernels, byte counts.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <unistd.h>

#include "cl/device.h"

using namespace spmmrt::clx;
namespace fs = std::filesystem;

namespace {

const std::string kTestTree = std::string(SPMMRT_SOURCE_DIR) + "/tests/cl/data/kernels";

// The cache root of the test suite, set before the first OpenCL call so that PoCL's cache
// (POCL_CACHE_DIR, derived from it) lives there too. It persists in the build tree: ctest runs each
// test in its own process, and a warm cache keeps the suite fast. Tests that need a cold build
// add a fresh nonce define.
struct CacheRoot {
  std::string dir = std::string(SPMMRT_BINARY_DIR) + "/tests/cl/test-cache";
  CacheRoot() {
    fs::create_directories(dir);
    setenv("SPMMRT_CACHE_DIR", dir.c_str(), 1);
    unsetenv("POCL_CACHE_DIR");
    unsetenv("SPMMRT_BINARY_CACHE");
    unsetenv("SPMMRT_DEVICE");
  }
};
CacheRoot& cache_root() {
  static CacheRoot r;
  return r;
}
const bool kInit = (cache_root(), true);

// A tiny program for the cache tests (cold builds of it are the cheapest possible).
const char* kTiny =
    "#include \"lib/outer.h\"\n"
    "__kernel void fill(__global float* out, float v, uint spin) {\n"
    "  out[get_global_id(0)] = test_outer(v);\n}\n";

// A define that no other run has used: makes a build cold even in a warm PoCL cache.
std::string nonce() {
  static std::mt19937_64 rng(std::random_device{}());
  return "TEST_NONCE=" + std::to_string(rng());
}

std::unique_ptr<Context> make(const char* binary_cache = nullptr) {
  if (binary_cache)
    setenv("SPMMRT_BINARY_CACHE", binary_cache, 1);
  else
    unsetenv("SPMMRT_BINARY_CACHE");
  auto c = Context::create("cpu");
  unsetenv("SPMMRT_BINARY_CACHE");
  c->set_quiet(true);
  c->set_kernel_dir(kTestTree);
  return c;
}

// Runs fill(out, v, spin) over n items and returns out.
std::vector<float> run_fill(Context& c, cl::Program& p, float v, size_t n, unsigned spin = 0) {
  cl::Kernel k(p, "fill");
  cl::Buffer out = c.alloc("fill_out", n * sizeof(float));
  k.setArg(0, out);
  k.setArg(1, v);
  k.setArg(2, cl_uint(spin));
  c.enqueue("fill", k, cl::NDRange(n), cl::NDRange(c.policy().local_size));
  std::vector<float> h(n);
  c.queue().enqueueReadBuffer(out, CL_TRUE, 0, n * sizeof(float), h.data());
  return h;
}

std::string build_error(Context& c, const std::string& main) {
  try {
    c.build(main, {});
  } catch (const BuildError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Context, BuildsAndRunsNestedIncludes) {
  auto c = make();
  Context::BuildReport r;
  cl::Program p = c->build("test/basic.cl", {"FILL_OFFSET=0.5f"}, &r);
  EXPECT_FALSE(r.key.empty());
  const auto h = run_fill(*c, p, 2.0f, 64);
  for (float x : h) EXPECT_EQ(x, 3.0f * 2.0f + 1.0f + 0.5f);  // test_outer: 3 v + 1
}

TEST(Context, EmbeddedKernelsByDefault) {
  auto c = Context::create("cpu");
  c->set_quiet(true);
  EXPECT_EQ(c->kernel_dir(), "");
  // A source given as text that includes a header of the real, embedded kernels tree.
  cl::Program p = c->build_source("tests/types_probe.cl",
                                  "#include \"common/types.h\"\n"
                                  "__kernel void probe(__global uint* o) {\n"
                                  "  o[0] = STATUS_WORDS; o[1] = (uint)sizeof(DevMaterial);\n}\n",
                                  {});
  cl::Kernel k(p, "probe");
  cl::Buffer o = c->alloc("probe", 2 * sizeof(uint32_t));
  k.setArg(0, o);
  c->enqueue("probe", k, cl::NDRange(1));
  uint32_t h[2] = {0, 0};
  c->queue().enqueueReadBuffer(o, CL_TRUE, 0, sizeof h, h);
  EXPECT_EQ(h[0], kStatusWords);
  EXPECT_EQ(h[1], 96u);  // 4 float4 + 8 scalars: the layout the host's types.h gives too
  EXPECT_THROW(c->set_kernel_dir("/nonexistent/spmmrt"), KernelSourceError);
}

TEST(Context, BuildErrorNamesOriginalFileAndLine) {
  auto c = make();
  const std::string e1 = build_error(*c, "test/broken_main.cl");
  EXPECT_NE(e1.find("lib/broken.h:4"), std::string::npos) << e1;
  EXPECT_NE(e1.find("test/broken_main.cl"), std::string::npos) << e1;
  const std::string e2 = build_error(*c, "test/broken_here.cl");
  EXPECT_NE(e2.find("test/broken_here.cl:4"), std::string::npos) << e2;
  // A BuildError is a DeviceError (exit code 3 at the CLI); resolution errors are too.
  EXPECT_THROW(c->build("test/missing.cl", {}), KernelSourceError);
  EXPECT_THROW(c->build("test/no_such_file.cl", {}), DeviceError);
  // Bad options are reported as a build failure with the options named.
  try {
    c->build("test/basic.cl", {"-cl-no-such-option"});
    ADD_FAILURE() << "bad option accepted";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("-cl-no-such-option"), std::string::npos) << e.what();
  }
}

TEST(Context, ProgramCacheKeysAndKinds) {
  const std::string n = nonce();
  auto a = make();
  Context::BuildReport cold, mem, other;
  a->set_quiet(false);
  testing::internal::CaptureStderr();
  cl::Program p1 = a->build("test/basic.cl", {n}, &cold);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("compiling kernels (test/basic.cl)"), std::string::npos) << err;
  a->set_quiet(true);
  EXPECT_FALSE(cold.cached);
  EXPECT_EQ(cold.cache_kind, "none");
  a->build("test/basic.cl", {n}, &mem);
  EXPECT_TRUE(mem.cached);
  EXPECT_EQ(mem.cache_kind, "memory");
  EXPECT_EQ(mem.key, cold.key);
  a->build("test/basic.cl", {n, "FILL_OFFSET=1.0f"}, &other);
  EXPECT_FALSE(other.cached);
  EXPECT_NE(other.key, cold.key);
  // A new context (a new run of the program): served by the persistent cache.
  auto b = make();
  Context::BuildReport warm;
  cl::Program p2 = b->build("test/basic.cl", {n}, &warm);
  EXPECT_TRUE(warm.cached);
  EXPECT_EQ(warm.key, cold.key);
  EXPECT_EQ(warm.cache_kind, b->info().is_pocl() ? "pocl" : "disk");
  EXPECT_EQ(run_fill(*b, p2, 1.0f, 16)[0], 4.0f);
  std::printf("basic.cl: cold %.1f ms, memory %.3f ms, new context (%s) %.1f ms\n", cold.ms, mem.ms,
              warm.cache_kind.c_str(), warm.ms);
}

TEST(Context, BinaryDiskCacheAndCorruption) {
  const std::string n = nonce();
  auto a = make("1");
  Context::BuildReport cold, disk, rebuilt, again;
  a->build_source("tiny.cl", kTiny, {n}, &cold);
  EXPECT_FALSE(cold.cached);
  const fs::path bin = fs::path(a->cache_dir()) / "programs" / (cold.key + ".bin");
  ASSERT_TRUE(fs::exists(bin)) << bin;
  auto b = make("1");
  cl::Program pb = b->build_source("tiny.cl", kTiny, {n}, &disk);
  EXPECT_TRUE(disk.cached);
  EXPECT_EQ(disk.cache_kind, "disk");
  EXPECT_EQ(run_fill(*b, pb, 2.0f, 16)[3], 7.0f);  // the binary really runs
  // Corrupt the entry: it is ignored, the program rebuilt from source and the entry rewritten.
  const auto size = fs::file_size(bin);
  {
    std::fstream f(bin, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(std::streamoff(size / 2));
    f.write("garbage!", 8);
  }
  auto c = make("1");
  cl::Program pc = c->build_source("tiny.cl", kTiny, {n}, &rebuilt);
  EXPECT_FALSE(rebuilt.cached);
  EXPECT_EQ(run_fill(*c, pc, 2.0f, 16)[0], 7.0f);
  fs::resize_file(bin, 10);  // truncated
  auto d = make("1");
  d->build_source("tiny.cl", kTiny, {n}, &rebuilt);
  EXPECT_FALSE(rebuilt.cached);
  auto e = make("1");
  e->build_source("tiny.cl", kTiny, {n}, &again);
  EXPECT_TRUE(again.cached);
  EXPECT_EQ(again.cache_kind, "disk");
  // Disabling the disk cache leaves only the memory cache.
  auto f = make("1");
  f->set_cache_dir("");
  Context::BuildReport none;
  f->build_source("tiny.cl", kTiny, {n}, &none);
  EXPECT_FALSE(none.cached);
  std::printf("basic.cl binary cache: cold %.1f ms, disk %.1f ms\n", cold.ms, disk.ms);
}

// Cold / cached compile times of the real megakernel (numbers for docs/PERFORMANCE.md).
// Disabled because it is a measurement: it times compiles (machine- and load-dependent, no
// timed assertion; a cold compile costs seconds of every CI run). Skipped, with the log
// printed, while the kernel does not build.
// Run with: test_cl_context --gtest_also_run_disabled_tests --gtest_filter='*CompileTimes*'
TEST(Context, DISABLED_MegakernelCompileTimes) {
  const std::string n = nonce();
  auto time_first_kernel = [](cl::Program& p) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<cl::Kernel> ks;
    p.createKernels(&ks);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  Context::BuildReport cold, pocl, bcold, disk;
  try {
    auto a = Context::create("cpu");
    a->set_quiet(true);
    cl::Program p = a->build("render/megakernel.cl", {n}, &cold);
    const double k1 = time_first_kernel(p);
    auto b = Context::create("cpu");
    b->set_quiet(true);
    cl::Program p2 = b->build("render/megakernel.cl", {n}, &pocl);
    const double k2 = time_first_kernel(p2);
    auto c = make("1");
    c->set_kernel_dir("");
    const std::string n2 = nonce();
    c->build("render/megakernel.cl", {n2}, &bcold);
    auto d = make("1");
    d->set_kernel_dir("");
    cl::Program p4 = d->build("render/megakernel.cl", {n2}, &disk);
    const double k4 = time_first_kernel(p4);
    std::printf("megakernel.cl (%zu bytes resolved): cold %.0f ms (+%.0f ms kernels), second "
                "context %s %.0f ms (+%.0f ms); binary path: cold %.0f ms, disk %.0f ms (+%.0f ms)\n",
                resolve_kernel_source("render/megakernel.cl", "").size(), cold.ms, k1,
                pocl.cache_kind.c_str(), pocl.ms, k2, bcold.ms, disk.ms, k4);
    EXPECT_TRUE(pocl.cached);
    EXPECT_TRUE(disk.cached);
  } catch (const KernelSourceError& e) {
    GTEST_SKIP() << e.what();
  } catch (const BuildError& e) {
    GTEST_SKIP() << e.what();
  }
}

TEST(Context, EnqueueRecordsStageTimes) {
  auto c = make();
  cl::Program p = c->build("test/basic.cl", {});
  cl::Kernel k(p, "fill");
  const size_t n = 4096;
  cl::Buffer out = c->alloc("out", n * sizeof(float));
  k.setArg(0, out);
  k.setArg(1, 1.0f);
  k.setArg(2, cl_uint(2000));
  c->reset_stage_times();
  for (int i = 0; i < 3; ++i) c->enqueue("fill", k, cl::NDRange(n), cl::NDRange(16));
  c->enqueue("fill_other", k, cl::NDRange(n));
  c->finish();
  const auto st = c->stage_times();
  ASSERT_EQ(st.size(), 2u);
  EXPECT_EQ(st[0].name, "fill");
  EXPECT_EQ(st[0].launches, 3u);
  EXPECT_GT(st[0].total_ms, 0.0);
  EXPECT_GT(st[0].last_ms, 0.0);
  EXPECT_LE(st[0].last_ms, st[0].total_ms);
  EXPECT_EQ(st[1].name, "fill_other");
  EXPECT_EQ(st[1].launches, 1u);
  std::printf("fill: 3 launches, %.3f ms device time\n", st[0].total_ms);
  c->reset_stage_times();
  EXPECT_TRUE(c->stage_times().empty());
  // An invalid launch shape names the stage and the error.
  try {
    c->enqueue("bad_shape", k, cl::NDRange(100), cl::NDRange(16));  // 100 % 16 != 0
    ADD_FAILURE();
  } catch (const DeviceError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad_shape"), std::string::npos) << m;
    EXPECT_NE(m.find("CL_INVALID_WORK_GROUP_SIZE"), std::string::npos) << m;
  }
  EXPECT_EQ(Context::round_up(100, 16), 112u);
}

TEST(Context, DebugSyncDefault) {
  setenv("SPMMRT_DEBUG_SYNC", "", 1);
  auto c = make();
  unsetenv("SPMMRT_DEBUG_SYNC");
#ifdef NDEBUG
  EXPECT_FALSE(c->debug_sync());
#else
  EXPECT_TRUE(c->debug_sync());  // debug builds wait and check after every launch
#endif
  EXPECT_EQ(c->cache_mode(), c->info().is_pocl() ? "pocl" : "binaries");
}

TEST(Context, DebugSyncChecksEachLaunch) {
  setenv("SPMMRT_DEBUG_SYNC", "1", 1);
  auto c = make();
  unsetenv("SPMMRT_DEBUG_SYNC");
  cl::Program p = c->build("test/basic.cl", {});
  EXPECT_TRUE(c->debug_sync());
  EXPECT_EQ(run_fill(*c, p, 1.0f, 32)[31], 4.0f);
  const auto st = c->stage_times();  // folded by the synchronous launch, no finish() needed
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].launches, 1u);
}

TEST(Context, StatusBufferRoundTrip) {
  auto c = make();
  cl::Program p = c->build("test/basic.cl", {});
  EXPECT_EQ(c->read_status(false), (std::array<uint32_t, kStatusWords>{}));  // zeroed at creation
  cl::Kernel k(p, "count_status");
  k.setArg(0, c->status_buffer());
  k.setArg(1, cl_uint(1));
  c->enqueue("count", k, cl::NDRange(1000));
  k.setArg(1, cl_uint(5));
  c->enqueue("count", k, cl::NDRange(24));
  c->finish();
  const auto s = c->read_status(true);
  EXPECT_EQ(s[1], 1000u);
  EXPECT_EQ(s[5], 24u);
  EXPECT_EQ(s[3], 1000u);  // max over both launches of (last id + 1)
  EXPECT_EQ(s[0] + s[2] + s[4] + s[6] + s[7], 0u);
  EXPECT_EQ(c->read_status(false), (std::array<uint32_t, kStatusWords>{}));  // reset
}

TEST(Context, UploadAccounting) {
  auto c = make();
  cl::Program p = c->build("test/basic.cl", {});
  EXPECT_NO_THROW(c->kernel(p, "fill"));
  try {
    c->kernel(p, "no_such_kernel");
    ADD_FAILURE();
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("count_status"), std::string::npos) << e.what();
  }
  const auto base = c->buffers();
  ASSERT_EQ(base.size(), 1u);  // the status buffer
  EXPECT_EQ(base[0].name, "status");
  EXPECT_EQ(base[0].bytes, kStatusWords * 4);
  std::vector<float> a(25, 1.5f), a2(50, 2.5f);
  c->upload("a", a.data(), a.size() * 4);
  cl::Buffer b = c->alloc("b", 4096);
  cl::Buffer a_new = c->upload("a", a2.data(), a2.size() * 4);  // replaced: latest size counts
  c->upload("empty", nullptr, 0);                                // OpenCL forbids 0-byte buffers
  const auto recs = c->buffers();
  ASSERT_EQ(recs.size(), 4u);
  EXPECT_EQ(recs[1].name, "a");
  EXPECT_EQ(recs[1].bytes, 200u);
  EXPECT_EQ(recs[2].name, "b");
  EXPECT_EQ(recs[2].bytes, 4096u);
  EXPECT_EQ(recs[3].bytes, 0u);
  EXPECT_EQ(c->buffer_bytes(), 32u + 200u + 4096u);
  // Contents: upload copies, alloc zero-fills.
  std::vector<float> ha(50);
  c->queue().enqueueReadBuffer(a_new, CL_TRUE, 0, 200, ha.data());
  EXPECT_EQ(ha, a2);
  std::vector<unsigned char> hb(4096, 0xff);
  c->queue().enqueueReadBuffer(b, CL_TRUE, 0, 4096, hb.data());
  EXPECT_EQ(hb, std::vector<unsigned char>(4096, 0));
  // Too large: a clear DeviceError naming the buffer and the size.
  try {
    c->alloc("accum", size_t(c->info().max_alloc_bytes) + 1);
    ADD_FAILURE();
  } catch (const DeviceError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("out of device memory"), std::string::npos) << m;
    EXPECT_NE(m.find("'accum'"), std::string::npos) << m;
    EXPECT_NE(m.find(std::to_string(c->info().max_alloc_bytes + 1) + " bytes"), std::string::npos) << m;
    EXPECT_NE(m.find(c->info().name), std::string::npos) << m;
  }
  EXPECT_THROW(c->upload("nodata", nullptr, 16), DeviceError);
}

TEST(Context, ImageUploads) {
  auto c = make();
  if (!c->info().image_support) GTEST_SKIP() << "no image support";
  cl::Program p = c->build("test/basic.cl", {});
  const size_t w = 5, h = 3, d = 2;
  std::vector<float> texels(w * h * d * 4);
  for (size_t i = 0; i < texels.size(); ++i) texels[i] = float(i) * 0.25f;
  const cl::ImageFormat fmt(CL_RGBA, CL_FLOAT);
  cl::Image2D img = c->upload_image2d("img2", fmt, w, h, texels.data());
  cl::Buffer out = c->alloc("img_out", w * h * d * 16);
  cl::Kernel k(p, "read_image2d");
  k.setArg(0, img);
  k.setArg(1, out);
  k.setArg(2, cl_int(w));
  c->enqueue("read_image2d", k, cl::NDRange(w, h));
  std::vector<float> back(w * h * 4);
  c->queue().enqueueReadBuffer(out, CL_TRUE, 0, back.size() * 4, back.data());
  EXPECT_EQ(back, std::vector<float>(texels.begin(), texels.begin() + long(w * h * 4)));
  cl::Image3D img3 = c->upload_image3d("img3", fmt, w, h, d, texels.data());
  cl::Kernel k3(p, "read_image3d");
  k3.setArg(0, img3);
  k3.setArg(1, out);
  k3.setArg(2, cl_int(w));
  k3.setArg(3, cl_int(h));
  c->enqueue("read_image3d", k3, cl::NDRange(w, h, d));
  std::vector<float> back3(texels.size());
  c->queue().enqueueReadBuffer(out, CL_TRUE, 0, back3.size() * 4, back3.data());
  EXPECT_EQ(back3, texels);
  size_t img_bytes = 0;
  for (const auto& r : c->buffers())
    if (r.name == "img2" || r.name == "img3") img_bytes += r.bytes;
  EXPECT_EQ(img_bytes, w * h * 16 + w * h * d * 16);
  EXPECT_THROW(c->upload_image2d("bad", fmt, 0, 0, texels.data()), DeviceError);
}
