// Device listing and selection (host/cl/device.h). Oracle: the device list of the ICD loader
// itself (clGetPlatformIDs / clGetDeviceIDs through the C API), independent of our enumeration.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "cl/device.h"

using namespace spmmrt::clx;

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

struct EnvGuard {
  std::string name;
  bool had;
  std::string old;
  EnvGuard(const char* n, const char* value) : name(n), had(std::getenv(n) != nullptr) {
    if (had) old = std::getenv(n);
    if (value)
      setenv(n, value, 1);
    else
      unsetenv(n);
  }
  ~EnvGuard() {
    if (had)
      setenv(name.c_str(), old.c_str(), 1);
    else
      unsetenv(name.c_str());
  }
};

// Total device count straight from the C API.
size_t c_api_device_count() {
  cl_uint np = 0;
  if (clGetPlatformIDs(0, nullptr, &np) != CL_SUCCESS) return 0;
  std::vector<cl_platform_id> ps(np);
  clGetPlatformIDs(np, ps.data(), nullptr);
  size_t total = 0;
  for (auto p : ps) {
    cl_uint nd = 0;
    if (clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &nd) == CL_SUCCESS) total += nd;
  }
  return total;
}

std::string error_of(const std::string& sel) {
  try {
    Context::create(sel);
  } catch (const DeviceError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Devices, ListFindsPocl) {
  const auto devs = list_devices();
  ASSERT_FALSE(devs.empty());
  EXPECT_EQ(devs.size(), c_api_device_count());
  bool pocl = false;
  for (size_t i = 0; i < devs.size(); ++i) {
    EXPECT_EQ(devs[i].index, int(i));
    EXPECT_FALSE(devs[i].name.empty());
    EXPECT_GT(devs[i].compute_units, 0u);
    EXPECT_GT(devs[i].global_mem_bytes, 0u);
    EXPECT_GE(devs[i].global_mem_bytes, devs[i].max_alloc_bytes);
    EXPECT_GT(devs[i].max_work_group_size, 0u);
    if (devs[i].is_pocl()) {
      pocl = true;
      EXPECT_EQ(devs[i].type, "cpu");
      EXPECT_FALSE(devs[i].gl_sharing);  // ECOSYSTEM-NOTES: PoCL has no cl_khr_gl_sharing
    }
  }
  EXPECT_TRUE(pocl) << format_device_table(devs);
  const std::string table = format_device_table(devs);
  EXPECT_NE(table.find(devs[0].name.substr(0, 20)), std::string::npos) << table;
  std::cout << table;
}

TEST(Devices, PolicyIsData) {
  DeviceInfo cpu;
  cpu.type = "cpu";
  cpu.max_work_group_size = 4096;
  cpu.image_support = true;
  const DevicePolicy pc = policy_for(cpu);
  EXPECT_FALSE(pc.use_images);  // PoCL emulates images: buffers
  EXPECT_GE(pc.local_size, 8u);  // work-group vectorizer needs >= 8
  EXPECT_LE(pc.local_size, 64u);
  EXPECT_EQ(pc.bvh_layout, "wide8");  // float8 node tests: what PoCL vectorizes
  // Traversal kernels on CPUs: work-groups of one work-item looping over 64 rays / pixels.
  EXPECT_EQ(pc.trace_local_size, 1u);
  EXPECT_EQ(pc.trace_items_per_work_item, kCpuTraceItemsPerWorkItem);
  DeviceInfo gpu = cpu;
  gpu.type = "gpu";
  const DevicePolicy pg = policy_for(gpu);
  EXPECT_EQ(pg.bvh_layout, "bvh2");
  EXPECT_TRUE(pg.use_images);
  EXPECT_EQ(pg.local_size, 64u);
  EXPECT_EQ(pg.trace_local_size, pg.local_size);  // GPUs: one ray / pixel per work-item
  EXPECT_EQ(pg.trace_items_per_work_item, 1u);
  EXPECT_LT(pg.max_pixels_per_launch, pc.max_pixels_per_launch);
  gpu.kernel_exec_timeout = true;
  EXPECT_LT(policy_for(gpu).max_pixels_per_launch, pg.max_pixels_per_launch);
  gpu.image_support = false;
  gpu.max_work_group_size = 32;
  EXPECT_FALSE(policy_for(gpu).use_images);
  EXPECT_EQ(policy_for(gpu).local_size, 32u);
  // Prefetching pushed BVH children: CPUs for large scenes only, GPUs (BVH2) never.
  EXPECT_EQ(pc.prefetch_min_triangles, kCpuPrefetchMinTriangles);
  EXPECT_EQ(pg.prefetch_min_triangles, 0u);
  EXPECT_FALSE(prefetch_bvh_nodes(pc, kCpuPrefetchMinTriangles - 1));
  EXPECT_TRUE(prefetch_bvh_nodes(pc, kCpuPrefetchMinTriangles));
  EXPECT_FALSE(prefetch_bvh_nodes(pg, size_t(1) << 30));
  DevicePolicy bvh2 = pc;
  bvh2.bvh_layout = "bvh2";  // the prefetch is in the Wide8 traversal only
  EXPECT_FALSE(prefetch_bvh_nodes(bvh2, size_t(1) << 30));
}

TEST(Devices, SelectByIndexTypeAndName) {
  EnvGuard g("SPMMRT_DEVICE", nullptr);
  const auto devs = list_devices();
  for (const auto& d : devs) {
    auto c = Context::create(std::to_string(d.index));
    EXPECT_EQ(c->info().index, d.index);
    EXPECT_EQ(c->info().name, d.name);
  }
  auto cpu = Context::create("cpu");
  EXPECT_EQ(cpu->info().type, "cpu");
  auto cpu2 = Context::create(" CPU ");
  EXPECT_EQ(cpu2->info().index, cpu->info().index);
  // Case-insensitive substring of the name, the vendor and the platform.
  const auto& d0 = devs[0];
  EXPECT_EQ(Context::create(lower(d0.name.substr(0, 6)))->info().index, 0);
  EXPECT_EQ(Context::create("portable computing")->info().platform, "Portable Computing Language");
  EXPECT_TRUE(Context::create("PoCL")->info().is_pocl());  // from the platform version
  // Default: first GPU, else first device.
  int first_gpu = -1;
  for (const auto& d : devs)
    if (d.type == "gpu" && first_gpu < 0) first_gpu = d.index;
  EXPECT_EQ(Context::create("")->info().index, first_gpu >= 0 ? first_gpu : 0);
}

TEST(Devices, SelectFromEnvironment) {
  const auto devs = list_devices();
  {
    EnvGuard g("SPMMRT_DEVICE", std::to_string(devs.size() - 1).c_str());
    EXPECT_EQ(Context::create("")->info().index, int(devs.size() - 1));
    // An explicit selector wins over the environment.
    EXPECT_EQ(Context::create("0")->info().index, 0);
  }
  {
    EnvGuard g("SPMMRT_DEVICE", "no-such-device-xyz");
    const std::string e = error_of("");
    EXPECT_NE(e.find("SPMMRT_DEVICE"), std::string::npos) << e;
    EXPECT_NE(e.find("no-such-device-xyz"), std::string::npos) << e;
  }
}

TEST(Devices, NoMatchListsDevices) {
  EnvGuard g("SPMMRT_DEVICE", nullptr);
  const auto devs = list_devices();
  const std::string e = error_of("no-such-device-xyz");
  EXPECT_NE(e.find("no-such-device-xyz"), std::string::npos) << e;
  EXPECT_NE(e.find(devs[0].name.substr(0, 20)), std::string::npos) << e;  // the device table
  EXPECT_NE(error_of(std::to_string(devs.size())).find("Available devices"), std::string::npos);
  EXPECT_NE(error_of("99999999999999999999").find("Available devices"), std::string::npos);
}

// Without any ICD the loader reports no platform: a DeviceError with install advice. Runs in a
// fresh process (threadsafe death test re-executes the binary), where the ICD loader has not been
// initialized yet and reads OCL_ICD_VENDORS.
TEST(DevicesDeathTest, NoPlatformGivesInstallAdvice) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        setenv("OCL_ICD_VENDORS", "/nonexistent/spmmrt-no-icd", 1);
        setenv("OPENCL_VENDOR_PATH", "/nonexistent/spmmrt-no-icd", 1);
        try {
          list_devices();
        } catch (const DeviceError& e) {
          std::cerr << e.what() << "\n";
          std::exit(3);
        }
        std::exit(0);
      },
      ::testing::ExitedWithCode(3), "no OpenCL platform.*apt-get install pocl-opencl-icd");
}

TEST(Devices, ErrorNames) {
  EXPECT_EQ(cl_error_name(CL_OUT_OF_RESOURCES), "CL_OUT_OF_RESOURCES");
  EXPECT_EQ(cl_error_name(-4), "CL_MEM_OBJECT_ALLOCATION_FAILURE");
  EXPECT_EQ(cl_error_name(-61), "CL_INVALID_BUFFER_SIZE");
  EXPECT_EQ(cl_error_name(-1001), "CL_PLATFORM_NOT_FOUND_KHR");
  EXPECT_EQ(cl_error_name(-12345), "CL_ERROR(-12345)");
}

TEST(Devices, CheckedCallNamesCallAndPlace) {
  try {
    SPMMRT_CL_CHECK(throw cl::Error(CL_INVALID_KERNEL_NAME, "clCreateKernel"));
    FAIL();
  } catch (const DeviceError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("CL_INVALID_KERNEL_NAME"), std::string::npos) << m;
    EXPECT_NE(m.find("clCreateKernel"), std::string::npos) << m;
    EXPECT_NE(m.find("test_devices.cpp:"), std::string::npos) << m;
  }
}
