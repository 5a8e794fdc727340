#include "cl/device.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <set>
#include <sstream>

#include <CL/cl_gl.h>  // CL_GL_CONTEXT_KHR (cl_khr_gl_sharing)

#include "common/types.h"

static_assert(STATUS_WORDS == spmmrt::clx::kStatusWords,
              "kStatusWords must match STATUS_WORDS of kernels/common/types.h");

namespace spmmrt::clx {

namespace {

// ---------------------------------------------------------------------------------------------
// Small helpers

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Some drivers pad info strings with NULs or spaces.
std::string clean(std::string s) {
  while (!s.empty() && (s.back() == '\0' || s.back() == ' ')) s.pop_back();
  return s;
}

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::string(v) : std::string();
}

std::string mib(uint64_t bytes) {
  char buf[64];
  if (bytes >= (uint64_t(1) << 30))
    std::snprintf(buf, sizeof buf, "%.1f GiB", double(bytes) / double(uint64_t(1) << 30));
  else
    std::snprintf(buf, sizeof buf, "%.1f MiB", double(bytes) / double(1 << 20));
  return buf;
}

// FNV-1a 64-bit (Fowler, Noll, Vo): a cache key, not a security hash.
uint64_t fnv1a(const std::string& s, uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}
uint64_t fnv1a_bytes(const unsigned char* p, size_t n, uint64_t h = 1469598103934665603ull) {
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

// "512.0 MiB (536870912 bytes)": exact where two sizes print alike.
std::string mib_exact(uint64_t bytes) { return mib(bytes) + " (" + std::to_string(bytes) + " bytes)"; }

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

bool is_memory_error(int code) {
  return code == CL_OUT_OF_RESOURCES || code == CL_MEM_OBJECT_ALLOCATION_FAILURE ||
         code == CL_OUT_OF_HOST_MEMORY || code == CL_INVALID_BUFFER_SIZE;
}

// The default cache root: $SPMMRT_CACHE_DIR, else $XDG_CACHE_HOME/spmmrt, else ~/.cache/spmmrt.
std::string default_cache_dir() {
  std::string d = env("SPMMRT_CACHE_DIR");
  if (!d.empty()) return d;
  d = env("XDG_CACHE_HOME");
  if (!d.empty()) return d + "/spmmrt";
  d = env("HOME");
  if (!d.empty()) return d + "/.cache/spmmrt";
  return "";
}

// PoCL keeps its own program cache keyed on the preprocessed source and options
// (PERFORMANCE-NOTES "PoCL 3.1 facts"). Point it under our cache directory unless the user chose
// one; this must happen before the first OpenCL call, since PoCL reads it at initialisation.
void prepare_environment() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (std::getenv("POCL_CACHE_DIR")) return;
    const std::string root = default_cache_dir();
    if (root.empty()) return;
    std::error_code ec;
    std::filesystem::create_directories(root + "/pocl", ec);
    if (!ec) setenv("POCL_CACHE_DIR", (root + "/pocl").c_str(), 0);
  });
}

// ---------------------------------------------------------------------------------------------
// Enumeration

struct Found {
  DeviceInfo info;
  cl::Platform platform;
  cl::Device device;
};

const char* const kInterestingExtensions[] = {
    "cl_khr_fp64",          "cl_khr_fp16",
    "cl_khr_gl_sharing",    "cl_khr_global_int32_base_atomics",
    "cl_khr_int64_base_atomics", "cl_khr_3d_image_writes",
    "cl_khr_subgroups",     "cl_intel_subgroups",
    "cl_nv_device_attribute_query", "cl_amd_device_attribute_query"};

DeviceInfo describe(const cl::Platform& p, int platform_index, const cl::Device& d, int index) {
  DeviceInfo i;
  i.index = index;
  i.platform_index = platform_index;
  i.platform = clean(p.getInfo<CL_PLATFORM_NAME>());
  i.platform_version = clean(p.getInfo<CL_PLATFORM_VERSION>());
  i.name = clean(d.getInfo<CL_DEVICE_NAME>());
  i.vendor = clean(d.getInfo<CL_DEVICE_VENDOR>());
  i.driver_version = clean(d.getInfo<CL_DRIVER_VERSION>());
  i.device_version = clean(d.getInfo<CL_DEVICE_VERSION>());
  const cl_device_type t = d.getInfo<CL_DEVICE_TYPE>();
  i.type = (t & CL_DEVICE_TYPE_GPU)           ? "gpu"
           : (t & CL_DEVICE_TYPE_CPU)         ? "cpu"
           : (t & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator"
                                              : "other";
  i.compute_units = d.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>();
  i.global_mem_bytes = d.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
  i.max_alloc_bytes = d.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>();
  i.local_mem_bytes = d.getInfo<CL_DEVICE_LOCAL_MEM_SIZE>();
  i.max_work_group_size = d.getInfo<CL_DEVICE_MAX_WORK_GROUP_SIZE>();
  i.image_support = d.getInfo<CL_DEVICE_IMAGE_SUPPORT>() != CL_FALSE;
  const std::string ext = clean(d.getInfo<CL_DEVICE_EXTENSIONS>());
  auto has = [&](const char* e) { return extension_listed(ext, e); };
  for (const char* e : kInterestingExtensions)
    if (has(e)) i.extensions_of_interest.push_back(e);
  i.fp64 = has("cl_khr_fp64");
  i.gl_sharing = has("cl_khr_gl_sharing");
#ifndef CL_DEVICE_KERNEL_EXEC_TIMEOUT_NV
#define CL_DEVICE_KERNEL_EXEC_TIMEOUT_NV 0x4005
#endif
  if (has("cl_nv_device_attribute_query")) {
    cl_bool timeout = CL_FALSE;
    if (clGetDeviceInfo(d(), CL_DEVICE_KERNEL_EXEC_TIMEOUT_NV, sizeof timeout, &timeout,
                        nullptr) == CL_SUCCESS)
      i.kernel_exec_timeout = timeout != CL_FALSE;
  }
  return i;
}

const char* kInstallAdvice =
    "Install an OpenCL driver (ICD): on Debian/Ubuntu `sudo apt-get install pocl-opencl-icd` "
    "gives the portable CPU device; GPU vendors ship their own ICDs. `clinfo -l` lists what the "
    "ICD loader sees (it reads /etc/OpenCL/vendors/*.icd, or $OCL_ICD_VENDORS).";

std::vector<Found> enumerate() {
  prepare_environment();
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error& e) {
    // The ICD loader answers CL_PLATFORM_NOT_FOUND_KHR (-1001) when no ICD is installed.
    throw DeviceError(std::string("no OpenCL platform found (clGetPlatformIDs: ") +
                      cl_error_name(e.err()) + "). " + kInstallAdvice);
  }
  std::vector<Found> out;
  for (size_t p = 0; p < platforms.size(); ++p) {
    std::vector<cl::Device> devices;
    try {
      platforms[p].getDevices(CL_DEVICE_TYPE_ALL, &devices);
    } catch (const cl::Error&) {
      continue;  // CL_DEVICE_NOT_FOUND: a platform without devices
    }
    for (const auto& d : devices) {
      try {
        out.push_back({describe(platforms[p], int(p), d, int(out.size())), platforms[p], d});
      } catch (const cl::Error& e) {
        throw DeviceError(describe_cl_error(e, "querying device info", __FILE__, __LINE__));
      }
    }
  }
  if (out.empty())
    throw DeviceError("no OpenCL device found (" + std::to_string(platforms.size()) +
                      " platform(s), none with a device). " + kInstallAdvice);
  return out;
}

// ---------------------------------------------------------------------------------------------
// On-disk program binaries: "SPMMRTPB", format version, key, payload size, FNV of payload.

constexpr char kMagic[8] = {'S', 'P', 'M', 'M', 'R', 'T', 'P', 'B'};
constexpr uint32_t kFormatVersion = 1;

bool load_binary(const std::string& path, const std::string& key, std::vector<unsigned char>* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  char magic[8];
  uint32_t version = 0, key_len = 0;
  uint64_t size = 0, hash = 0;
  if (!f.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0) return false;
  if (!f.read(reinterpret_cast<char*>(&version), 4) || version != kFormatVersion) return false;
  if (!f.read(reinterpret_cast<char*>(&key_len), 4) || key_len != key.size()) return false;
  std::string k(key_len, '\0');
  if (!f.read(&k[0], key_len) || k != key) return false;
  if (!f.read(reinterpret_cast<char*>(&size), 8) || !f.read(reinterpret_cast<char*>(&hash), 8))
    return false;
  if (size == 0 || size > (uint64_t(1) << 31)) return false;
  out->resize(size_t(size));
  if (!f.read(reinterpret_cast<char*>(out->data()), std::streamsize(size))) return false;
  if (f.peek() != std::char_traits<char>::eof()) return false;  // trailing garbage
  return fnv1a_bytes(out->data(), out->size()) == hash;
}

void store_binary(const std::string& dir, const std::string& path, const std::string& key,
                  const std::vector<unsigned char>& bin) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return;
  // Write to a unique temporary and rename: concurrent processes never see a half file.
  const std::string tmp = path + ".tmp" + std::to_string(uint64_t(
      std::chrono::steady_clock::now().time_since_epoch().count()));
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return;
    const uint32_t key_len = uint32_t(key.size());
    const uint64_t size = bin.size(), hash = fnv1a_bytes(bin.data(), bin.size());
    f.write(kMagic, 8);
    f.write(reinterpret_cast<const char*>(&kFormatVersion), 4);
    f.write(reinterpret_cast<const char*>(&key_len), 4);
    f.write(key.data(), std::streamsize(key.size()));
    f.write(reinterpret_cast<const char*>(&size), 8);
    f.write(reinterpret_cast<const char*>(&hash), 8);
    f.write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
    if (!f) {
      f.close();
      std::filesystem::remove(tmp, ec);
      return;
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) std::filesystem::remove(tmp, ec);
}

size_t image_element_bytes(const cl::ImageFormat& f) {
  size_t channels = 4;
  switch (f.image_channel_order) {
    case CL_R: case CL_A: case CL_INTENSITY: case CL_LUMINANCE: case CL_Rx: channels = 1; break;
    case CL_RG: case CL_RA: case CL_RGx: channels = 2; break;
    case CL_RGB: case CL_RGBx: channels = 3; break;
    default: channels = 4; break;
  }
  switch (f.image_channel_data_type) {
    case CL_SNORM_INT8: case CL_UNORM_INT8: case CL_SIGNED_INT8: case CL_UNSIGNED_INT8:
      return channels;
    case CL_SNORM_INT16: case CL_UNORM_INT16: case CL_SIGNED_INT16: case CL_UNSIGNED_INT16:
    case CL_HALF_FLOAT:
      return 2 * channels;
    case CL_UNORM_SHORT_565: case CL_UNORM_SHORT_555: return 2;
    case CL_UNORM_INT_101010: return 4;
    default: return 4 * channels;  // 32-bit types
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::string cl_error_name(int code) {
  switch (code) {
#define E(x) case x: return #x;
    E(CL_SUCCESS) E(CL_DEVICE_NOT_FOUND) E(CL_DEVICE_NOT_AVAILABLE) E(CL_COMPILER_NOT_AVAILABLE)
    E(CL_MEM_OBJECT_ALLOCATION_FAILURE) E(CL_OUT_OF_RESOURCES) E(CL_OUT_OF_HOST_MEMORY)
    E(CL_PROFILING_INFO_NOT_AVAILABLE) E(CL_MEM_COPY_OVERLAP) E(CL_IMAGE_FORMAT_MISMATCH)
    E(CL_IMAGE_FORMAT_NOT_SUPPORTED) E(CL_BUILD_PROGRAM_FAILURE) E(CL_MAP_FAILURE)
    E(CL_MISALIGNED_SUB_BUFFER_OFFSET) E(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
    E(CL_COMPILE_PROGRAM_FAILURE) E(CL_LINKER_NOT_AVAILABLE) E(CL_LINK_PROGRAM_FAILURE)
    E(CL_DEVICE_PARTITION_FAILED) E(CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
    E(CL_INVALID_VALUE) E(CL_INVALID_DEVICE_TYPE) E(CL_INVALID_PLATFORM) E(CL_INVALID_DEVICE)
    E(CL_INVALID_CONTEXT) E(CL_INVALID_QUEUE_PROPERTIES) E(CL_INVALID_COMMAND_QUEUE)
    E(CL_INVALID_HOST_PTR) E(CL_INVALID_MEM_OBJECT) E(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR)
    E(CL_INVALID_IMAGE_SIZE) E(CL_INVALID_SAMPLER) E(CL_INVALID_BINARY) E(CL_INVALID_BUILD_OPTIONS)
    E(CL_INVALID_PROGRAM) E(CL_INVALID_PROGRAM_EXECUTABLE) E(CL_INVALID_KERNEL_NAME)
    E(CL_INVALID_KERNEL_DEFINITION) E(CL_INVALID_KERNEL) E(CL_INVALID_ARG_INDEX)
    E(CL_INVALID_ARG_VALUE) E(CL_INVALID_ARG_SIZE) E(CL_INVALID_KERNEL_ARGS)
    E(CL_INVALID_WORK_DIMENSION) E(CL_INVALID_WORK_GROUP_SIZE) E(CL_INVALID_WORK_ITEM_SIZE)
    E(CL_INVALID_GLOBAL_OFFSET) E(CL_INVALID_EVENT_WAIT_LIST) E(CL_INVALID_EVENT)
    E(CL_INVALID_OPERATION) E(CL_INVALID_GL_OBJECT) E(CL_INVALID_BUFFER_SIZE)
    E(CL_INVALID_MIP_LEVEL) E(CL_INVALID_GLOBAL_WORK_SIZE) E(CL_INVALID_PROPERTY)
    E(CL_INVALID_IMAGE_DESCRIPTOR) E(CL_INVALID_COMPILER_OPTIONS) E(CL_INVALID_LINKER_OPTIONS)
    E(CL_INVALID_DEVICE_PARTITION_COUNT)
#undef E
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR";
    default: return "CL_ERROR(" + std::to_string(code) + ")";
  }
}

std::string describe_cl_error(const cl::Error& e, const std::string& what, const char* file,
                              int line) {
  std::string msg = what + " failed: " + (e.what() ? e.what() : "?") + ": " +
                    cl_error_name(e.err()) + " (" + std::to_string(e.err()) + ")";
  if (file) msg += " at " + std::string(file) + ":" + std::to_string(line);
  return msg;
}

bool DeviceInfo::is_pocl() const {
  return lower(platform).find("portable computing language") != std::string::npos ||
         lower(platform).find("pocl") != std::string::npos;
}

std::vector<DeviceInfo> list_devices() {
  std::vector<DeviceInfo> out;
  for (auto& f : enumerate()) out.push_back(f.info);
  return out;
}

std::string format_device_table(const std::vector<DeviceInfo>& devs) {
  std::ostringstream s;
  char buf[512];
  std::snprintf(buf, sizeof buf, "%3s  %-5s %-40s %4s %10s %10s %8s %-6s %-4s\n", "#", "type",
                "name", "CUs", "memory", "max alloc", "local", "images", "fp64");
  s << buf;
  for (const auto& d : devs) {
    std::snprintf(buf, sizeof buf, "%3d  %-5s %-40.40s %4u %10s %10s %5llu KiB %-6s %-4s\n",
                  d.index, d.type.c_str(), d.name.c_str(), d.compute_units,
                  mib(d.global_mem_bytes).c_str(), mib(d.max_alloc_bytes).c_str(),
                  static_cast<unsigned long long>(d.local_mem_bytes / 1024),
                  d.image_support ? "yes" : "no", d.fp64 ? "yes" : "no");
    s << buf;
    s << "     platform " << d.platform_index << ": " << d.platform << " (" << d.platform_version
      << "); vendor " << d.vendor << "; " << d.device_version << "; driver " << d.driver_version;
    if (d.kernel_exec_timeout) s << "; display watchdog active";
    s << "\n";
    if (!d.extensions_of_interest.empty()) {
      s << "     extensions:";
      for (const auto& e : d.extensions_of_interest) s << " " << e;
      s << "\n";
    }
  }
  return s.str();
}

DevicePolicy policy_for(const DeviceInfo& d) {
  DevicePolicy p;
  // GPUs: the two-box BVH2 node; CPUs: the 8-wide node whose tests use float8, which PoCL maps
  // to AVX (measured faster on every ray kind, perf/embree_compare, docs/PERFORMANCE.md).
  p.bvh_layout = (d.type == "gpu" || d.type == "accelerator") ? "bvh2" : "wide8";
  const size_t wg = d.max_work_group_size ? d.max_work_group_size : 1;
  if (d.type == "gpu" || d.type == "accelerator") {
    // GPUs sample textures in hardware; 64 covers a wavefront / two warps. Launches stay small
    // so one enqueue is well under a second (display watchdogs, PERFORMANCE-NOTES).
    p.use_images = d.image_support;
    p.local_size = std::min<size_t>(64, wg);
    p.max_pixels_per_launch = d.kernel_exec_timeout ? (size_t(1) << 17) : (size_t(1) << 19);
    p.trace_local_size = p.local_size;
    p.trace_items_per_work_item = 1;
  } else {
    // PoCL emulates images in software (format decode per read): buffers are faster. Its
    // work-group vectorizer needs local size >= 8 for straight-line shading (PERFORMANCE-NOTES);
    // 16 fills an AVX-512 register of floats. No watchdog: large launches.
    p.use_images = false;
    p.local_size = std::max<size_t>(1, std::min<size_t>(16, wg));
    p.max_pixels_per_launch = size_t(1) << 22;
    p.prefetch_min_triangles = kCpuPrefetchMinTriangles;
    p.trace_local_size = 1;
    p.trace_items_per_work_item = kCpuTraceItemsPerWorkItem;
  }
  return p;
}

bool prefetch_bvh_nodes(const DevicePolicy& p, size_t triangles) {
  return p.bvh_layout == "wide8" && p.prefetch_min_triangles > 0 && triangles >= p.prefetch_min_triangles;
}

// ---------------------------------------------------------------------------------------------
// Context

bool extension_listed(const std::string& extensions, const std::string& name) {
  if (name.empty()) return false;
  std::string ext = " " + extensions + " ";
  for (char& c : ext)
    if (c == '\t' || c == '\n' || c == '\r') c = ' ';
  return ext.find(" " + name + " ") != std::string::npos;
}

std::vector<cl_context_properties> context_properties(cl_platform_id platform,
                                                      const std::vector<cl_context_properties>& extra) {
  if (extra.size() % 2 != 0)
    throw DeviceError("OpenCL context properties: " + std::to_string(extra.size()) +
                      " entries given; expected (key, value) pairs without the terminating 0");
  std::vector<cl_context_properties> p;
  p.reserve(extra.size() + 3);
  p.push_back(CL_CONTEXT_PLATFORM);
  p.push_back(reinterpret_cast<cl_context_properties>(platform));
  for (size_t i = 0; i < extra.size(); i += 2) {
    if (extra[i] == 0)
      throw DeviceError("OpenCL context properties: key " + std::to_string(i / 2) +
                        " is 0, which would end the list early");
    if (extra[i] == CL_CONTEXT_PLATFORM)
      throw DeviceError("OpenCL context properties: CL_CONTEXT_PLATFORM is set by the device selection");
    p.push_back(extra[i]);
    p.push_back(extra[i + 1]);
  }
  p.push_back(0);
  return p;
}

std::unique_ptr<Context> Context::create(const std::string& selector) { return create(selector, {}); }

std::unique_ptr<Context> Context::create(const std::string& selector,
                                         const std::vector<cl_context_properties>& extra_properties) {
  std::vector<Found> found = enumerate();
  std::string sel = trim(selector);
  std::string origin = "device selector";
  if (sel.empty()) {
    sel = trim(env("SPMMRT_DEVICE"));
    origin = "SPMMRT_DEVICE";
  }
  const Found* pick = nullptr;
  if (sel.empty()) {
    for (const auto& f : found)
      if (f.info.type == "gpu") {
        pick = &f;
        break;
      }
    if (!pick) pick = &found.front();
  } else if (std::all_of(sel.begin(), sel.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    const unsigned long idx = sel.size() > 9 ? ~0ul : std::stoul(sel);
    if (idx < found.size()) pick = &found[idx];
  } else {
    const std::string ls = lower(sel);
    if (ls == "cpu" || ls == "gpu" || ls == "accelerator") {
      for (const auto& f : found)
        if (f.info.type == ls) {
          pick = &f;
          break;
        }
    } else {
      for (const auto& f : found)
        if (lower(f.info.name).find(ls) != std::string::npos ||
            lower(f.info.vendor).find(ls) != std::string::npos ||
            lower(f.info.platform).find(ls) != std::string::npos ||
            lower(f.info.platform_version).find(ls) != std::string::npos) {  // "pocl"
          pick = &f;
          break;
        }
    }
  }
  if (!pick) {
    std::vector<DeviceInfo> infos;
    for (const auto& f : found) infos.push_back(f.info);
    throw DeviceError("no OpenCL device matches " + origin + " '" + sel +
                      "' (give an index, cpu, gpu, or part of a device, vendor or platform "
                      "name). Available devices:\n" + format_device_table(infos));
  }

  std::unique_ptr<Context> c(new Context());
  c->info_ = pick->info;
  c->policy_ = policy_for(c->info_);
  c->platform_ = pick->platform;
  c->device_ = pick->device;
  c->cache_dir_ = default_cache_dir();
  // PoCL: reading CL_PROGRAM_BINARIES back costs another compile (PERFORMANCE-NOTES); its own
  // source-keyed cache (POCL_CACHE_DIR, set by prepare_environment) serves instead. Override
  // with SPMMRT_BINARY_CACHE=0/1 (measurements in tests/cl/README.md).
  c->use_binary_cache_ = !c->info_.is_pocl();
  const std::string bc = env("SPMMRT_BINARY_CACHE");
  if (bc == "0") c->use_binary_cache_ = false;
  if (bc == "1") c->use_binary_cache_ = true;
#ifndef NDEBUG
  c->debug_sync_ = true;
#endif
  if (env("SPMMRT_DEBUG_SYNC") == "1") c->debug_sync_ = true;
  if (env("SPMMRT_DEBUG_SYNC") == "0") c->debug_sync_ = false;
  try {
    if (extra_properties.empty()) {
      c->context_ = cl::Context(c->device_);
    } else {
      const std::vector<cl_context_properties> props = context_properties(c->platform_(), extra_properties);
      c->context_ = cl::Context(c->device_, props.data());
      for (size_t i = 0; i < extra_properties.size(); i += 2)
        if (extra_properties[i] == CL_GL_CONTEXT_KHR) c->shares_gl_ = true;
    }
    c->queue_ = cl::CommandQueue(c->context_, c->device_, CL_QUEUE_PROFILING_ENABLE);
  } catch (const cl::Error& e) {
    throw DeviceError(describe_cl_error(e, "creating a context and queue on '" + c->info_.name + "'",
                                        __FILE__, __LINE__));
  }
  c->status_ = c->alloc("status", kStatusWords * sizeof(uint32_t));
  return c;
}

Context::~Context() {
  try {
    if (queue_()) queue_.finish();
  } catch (...) {
  }
}

void Context::set_kernel_dir(const std::string& dir) {
  if (!dir.empty()) DiskKernelSource check(dir);  // throws KernelSourceError if not a directory
  kernel_dir_ = dir;
}

void Context::set_cache_dir(const std::string& dir) { cache_dir_ = dir; }

std::string Context::cache_mode() const {
  if (use_binary_cache_) return cache_dir_.empty() ? "memory" : "binaries";
  return info_.is_pocl() && env("POCL_KERNEL_CACHE") != "0" ? "pocl" : "memory";
}

void Context::rethrow(const cl::Error& e, const std::string& what) const {
  std::string msg = describe_cl_error(e, what + " on '" + info_.name + "'", nullptr, 0);
  if (e.err() == CL_OUT_OF_RESOURCES)
    msg += ". The device ran out of resources (a kernel may have run too long or used too many "
           "registers); the context may be unusable after this";
  throw DeviceError(msg);
}

cl::Program Context::build(const std::string& main_file, const std::vector<std::string>& defines,
                           BuildReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  ResolvedSource src = kernel_dir_.empty()
                           ? resolve_kernel(main_file, EmbeddedKernelSource())
                           : resolve_kernel(main_file, DiskKernelSource(kernel_dir_));
  cl::Program p = build_resolved(main_file, src, defines, report);
  if (report) report->ms = ms_since(t0);
  return p;
}

cl::Program Context::build_source(const std::string& virtual_name, const std::string& text,
                                  const std::vector<std::string>& defines, BuildReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  ResolvedSource src =
      kernel_dir_.empty()
          ? resolve_kernel_text(virtual_name, text, EmbeddedKernelSource())
          : resolve_kernel_text(virtual_name, text, DiskKernelSource(kernel_dir_));
  cl::Program p = build_resolved(virtual_name, src, defines, report);
  if (report) report->ms = ms_since(t0);
  return p;
}

cl::Program Context::build_resolved(const std::string& label, const ResolvedSource& src,
                                    const std::vector<std::string>& defines, BuildReport* report) {
  std::string options;
  for (const auto& d : defines) {
    const std::string t = trim(d);
    if (t.empty()) continue;
    options += (options.empty() ? "" : " ") + (t[0] == '-' ? t : "-D" + t);
  }
  const std::string key =
      hex64(fnv1a(src.text)) + "-" +
      hex64(fnv1a(options + "\n" + info_.name + "\n" + info_.driver_version + "\n" +
                  info_.platform_version + "\n" + info_.device_version));
  BuildReport local;
  BuildReport& r = report ? *report : local;
  r = BuildReport();
  r.key = key;

  if (auto it = programs_.find(key); it != programs_.end()) {
    r.cached = true;
    r.cache_kind = "memory";
    return it->second;
  }

  const std::vector<cl::Device> devs{device_};
  const std::string bin_path = cache_dir_.empty() ? "" : cache_dir_ + "/programs/" + key + ".bin";
  // PoCL path: a marker per key records that PoCL's cache holds this program. It lives inside
  // PoCL's cache directory, so clearing that cache clears the markers too.
  const std::string pocl_dir = env("POCL_CACHE_DIR");
  const std::string mark_dir = !pocl_dir.empty()     ? pocl_dir + "/spmmrt-markers"
                               : cache_dir_.empty() ? ""
                                                    : cache_dir_ + "/programs";
  const std::string mark_path = mark_dir.empty() ? "" : mark_dir + "/" + key + ".pocl";

  // 1. Our on-disk binary cache.
  if (use_binary_cache_ && !bin_path.empty()) {
    std::vector<unsigned char> bin;
    if (load_binary(bin_path, key, &bin)) {
      try {
        std::vector<cl_int> status;
        cl::Program p(context_, devs, cl::Program::Binaries{bin}, &status);
        p.build(devs, options.c_str());
        r.cached = true;
        r.cache_kind = "disk";
        r.log = clean(p.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_));
        programs_[key] = p;
        return p;
      } catch (const cl::Error&) {
        // A stale or corrupt binary (driver changed behind the key): rebuild from source.
      }
    }
  }

  // 2. From source (PoCL's own cache may serve it).
  const bool pocl_cache = !use_binary_cache_ && info_.is_pocl() && env("POCL_KERNEL_CACHE") != "0";
  std::error_code ec;
  const bool expect_warm = pocl_cache && !mark_path.empty() && std::filesystem::exists(mark_path, ec);
  const bool announce = !quiet_ && !expect_warm;
  const auto t0 = std::chrono::steady_clock::now();
  // PoCL's compiler prints its own diagnostics counts to stderr, hence whole lines here.
  if (announce) std::cerr << "spmmrt: compiling kernels (" << label << ")..." << std::endl;
  cl::Program p;
  try {
    p = cl::Program(context_, src.text);
    p.build(devs, options.c_str());
  } catch (const cl::Error& e) {
    if (announce) std::cerr << "spmmrt: kernel build failed\n";
    std::string log;
    try {
      log = clean(p.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_));
    } catch (const cl::Error&) {
    }
    if (e.err() != CL_BUILD_PROGRAM_FAILURE && e.err() != CL_INVALID_BUILD_OPTIONS &&
        log.empty())
      rethrow(e, "building kernel program '" + label + "'");
    throw BuildError("kernel build of '" + label + "' failed on '" + info_.name + "' (" +
                     cl_error_name(e.err()) + ", options: '" + options + "'). Build log:\n" +
                     map_build_log(log, src));
  }
  if (announce) std::cerr << "spmmrt: kernels compiled in " << ms_since(t0) / 1000.0 << " s\n";
  r.log = map_build_log(clean(p.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_)), src);
  r.cached = expect_warm;
  r.cache_kind = expect_warm ? "pocl" : "none";
  programs_[key] = p;

  if (use_binary_cache_ && !bin_path.empty()) {
    try {
      auto bins = p.getInfo<CL_PROGRAM_BINARIES>();
      if (!bins.empty() && !bins[0].empty()) store_binary(cache_dir_ + "/programs", bin_path, key, bins[0]);
    } catch (const cl::Error&) {
    }
  } else if (pocl_cache && !mark_path.empty() && !expect_warm) {
    std::filesystem::create_directories(mark_dir, ec);
    std::ofstream(mark_path) << label << "\n" << options << "\n";
  }
  return p;
}

void Context::enqueue(const std::string& name, cl::Kernel& k, const cl::NDRange& global,
                      const cl::NDRange& local) {
  size_t items = global.dimensions() ? 1 : 0;
  for (size_t i = 0; i < global.dimensions(); ++i) items *= global.get()[i];
  if (items == 0) return;  // nothing to do (OpenCL rejects empty ranges); not counted as a launch
  auto it = stage_index_.find(name);
  if (it == stage_index_.end()) {
    it = stage_index_.emplace(name, stages_.size()).first;
    StageTime st;
    st.name = name;
    stages_.push_back(st);
  }
  auto shape = [&]() {
    std::string s = "global ";
    for (size_t i = 0; i < global.dimensions(); ++i) s += (i ? "x" : "") + std::to_string(global.get()[i]);
    if (local.dimensions()) {
      s += ", local ";
      for (size_t i = 0; i < local.dimensions(); ++i) s += (i ? "x" : "") + std::to_string(local.get()[i]);
    }
    return s;
  };
  auto kernel_name = [&]() {
    try {
      return k.getInfo<CL_KERNEL_FUNCTION_NAME>();
    } catch (...) {
      return std::string("?");
    }
  };
  cl::Event ev;
  try {
    queue_.enqueueNDRangeKernel(k, cl::NullRange, global, local, nullptr, &ev);
  } catch (const cl::Error& e) {
    rethrow(e, "enqueue of stage '" + name + "' (kernel " + clean(kernel_name()) + ", " + shape() + ")");
  }
  pending_.push_back({it->second, ev});
  if (debug_sync_) {
    try {
      ev.wait();
    } catch (const cl::Error& e) {
      rethrow(e, "stage '" + name + "' (kernel " + clean(kernel_name()) + ", " + shape() + ")");
    }
    fold_events(false);
  } else if (pending_.size() >= 1024) {
    // Bound the list: the queue is in order, so once the oldest launch is done, all before it are.
    try {
      pending_.front().event.wait();
    } catch (const cl::Error&) {
      // reported by fold_events through the event status
    }
    fold_events(false);
  }
}

void Context::fold_events(bool wait) {
  if (wait) {
    try {
      queue_.finish();
    } catch (const cl::Error& e) {
      rethrow(e, "clFinish");
    }
  }
  std::vector<Pending> keep;
  std::string failed;
  for (auto& p : pending_) {
    cl_int status = CL_COMPLETE;
    try {
      status = p.event.getInfo<CL_EVENT_COMMAND_EXECUTION_STATUS>();
    } catch (const cl::Error&) {
      status = CL_COMPLETE;
    }
    StageTime& st = stages_[p.stage];
    if (status < 0) {
      failed = st.name + ": " + cl_error_name(status);
      continue;
    }
    if (status != CL_COMPLETE) {
      keep.push_back(p);
      continue;
    }
    double ms = 0;
    try {
      const cl_ulong a = p.event.getProfilingInfo<CL_PROFILING_COMMAND_START>();
      const cl_ulong b = p.event.getProfilingInfo<CL_PROFILING_COMMAND_END>();
      ms = b > a ? double(b - a) * 1e-6 : 0.0;
    } catch (const cl::Error&) {
    }
    st.launches += 1;
    st.total_ms += ms;
    st.last_ms = ms;
  }
  pending_.swap(keep);
  if (!failed.empty())
    throw DeviceError("a kernel launch failed on '" + info_.name + "' (stage " + failed + ")");
}

void Context::finish() { fold_events(true); }

cl::Kernel Context::kernel(const cl::Program& program, const std::string& name) {
  try {
    return cl::Kernel(program, name.c_str());
  } catch (const cl::Error& e) {
    std::string names;
    try {
      names = clean(program.getInfo<CL_PROGRAM_KERNEL_NAMES>());
    } catch (const cl::Error&) {
    }
    throw DeviceError(describe_cl_error(e, "creating kernel '" + name + "' on '" + info_.name + "'",
                                        nullptr, 0) +
                      " (the program has: " + names + ")");
  }
}

std::vector<Context::StageTime> Context::stage_times() {
  fold_events(false);
  return stages_;
}

void Context::reset_stage_times() {
  fold_events(false);
  pending_.clear();  // in-flight launches no longer count
  stages_.clear();
  stage_index_.clear();
}

void Context::account(const std::string& name, size_t bytes) {
  auto it = buffer_index_.find(name);
  if (it == buffer_index_.end()) {
    buffer_index_[name] = buffers_.size();
    buffers_.push_back({name, bytes});
  } else {
    buffers_[it->second].bytes = bytes;
  }
}

std::vector<Context::BufferRecord> Context::buffers() const { return buffers_; }

size_t Context::buffer_bytes() const {
  size_t s = 0;
  for (const auto& b : buffers_) s += b.bytes;
  return s;
}

namespace {
// Minimum size of the placeholder allocated for a zero-byte request.
constexpr size_t kEmptyBufferBytes = 16;
}  // namespace

void Context::check_alloc_size(const std::string& what, size_t bytes) const {
  if (bytes > info_.max_alloc_bytes)
    throw DeviceError("out of device memory: " + what + " = " + std::to_string(bytes) +
                      " bytes exceeds the largest allocation of '" + info_.name + "' (" +
                      mib_exact(info_.max_alloc_bytes) + ")");
}

void Context::rethrow_alloc(const cl::Error& e, const std::string& what) const {
  if (is_memory_error(e.err()))
    throw DeviceError("out of device memory " + what + " on '" + info_.name + "' (" +
                      cl_error_name(e.err()) + "; device memory " + mib(info_.global_mem_bytes) +
                      ", already allocated " + mib(buffer_bytes()) + ")");
  rethrow(e, what);
}

cl::Buffer Context::upload(const std::string& name, const void* data, size_t bytes,
                           cl_mem_flags flags) {
  const std::string what = "uploading '" + name + "' (" + mib(bytes) + ")";
  if (bytes > 0 && !data) throw DeviceError(what + ": no host data");
  check_alloc_size(what, bytes);
  cl::Buffer b;
  try {
    if (bytes == 0) {
      const unsigned char zeros[kEmptyBufferBytes] = {};
      b = cl::Buffer(context_, (flags & ~CL_MEM_USE_HOST_PTR) | CL_MEM_COPY_HOST_PTR,
                     kEmptyBufferBytes, const_cast<unsigned char*>(zeros));
    } else {
      if (!(flags & CL_MEM_USE_HOST_PTR)) flags |= CL_MEM_COPY_HOST_PTR;
      b = cl::Buffer(context_, flags, bytes, const_cast<void*>(data));
    }
  } catch (const cl::Error& e) {
    rethrow_alloc(e, what);
  }
  account(name, bytes);
  return b;
}

cl::Buffer Context::alloc(const std::string& name, size_t bytes, cl_mem_flags flags) {
  const std::string what = "allocating '" + name + "' (" + mib(bytes) + ")";
  check_alloc_size(what, bytes);
  const size_t n = std::max(bytes, kEmptyBufferBytes);
  cl::Buffer b;
  try {
    b = cl::Buffer(context_, flags, n);
    // Zero-fill: deterministic contents, and drivers that allocate lazily fail here, at a named
    // place, instead of in some later kernel launch.
    const cl_uchar zero = 0;
    queue_.enqueueFillBuffer(b, zero, 0, n);
    queue_.finish();
  } catch (const cl::Error& e) {
    rethrow_alloc(e, what);
  }
  account(name, bytes);
  return b;
}

cl::Image2D Context::upload_image2d(const std::string& name, const cl::ImageFormat& format,
                                    size_t w, size_t h, const void* data) {
  const size_t bytes = w * h * image_element_bytes(format);
  const std::string what = "uploading image '" + name + "' (" + std::to_string(w) + "x" +
                           std::to_string(h) + ", " + mib(bytes) + ")";
  if (!info_.image_support) throw DeviceError(what + ": '" + info_.name + "' has no image support");
  if (!data || w == 0 || h == 0) throw DeviceError(what + ": empty image or no host data");
  try {
    cl::Image2D img(context_, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, format, w, h, 0,
                    const_cast<void*>(data));
    account(name, bytes);
    return img;
  } catch (const cl::Error& e) {
    rethrow_alloc(e, what);
  }
}

cl::Image3D Context::upload_image3d(const std::string& name, const cl::ImageFormat& format,
                                    size_t w, size_t h, size_t d, const void* data) {
  const size_t bytes = w * h * d * image_element_bytes(format);
  const std::string what = "uploading image '" + name + "' (" + std::to_string(w) + "x" +
                           std::to_string(h) + "x" + std::to_string(d) + ", " + mib(bytes) + ")";
  if (!info_.image_support) throw DeviceError(what + ": '" + info_.name + "' has no image support");
  if (!data || w == 0 || h == 0 || d == 0) throw DeviceError(what + ": empty image or no host data");
  try {
    cl::Image3D img(context_, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, format, w, h, d, 0, 0,
                    const_cast<void*>(data));
    account(name, bytes);
    return img;
  } catch (const cl::Error& e) {
    rethrow_alloc(e, what);
  }
}

std::array<uint32_t, kStatusWords> Context::read_status(bool reset) {
  std::array<uint32_t, kStatusWords> s{};
  try {
    queue_.enqueueReadBuffer(status_, CL_TRUE, 0, sizeof(uint32_t) * kStatusWords, s.data());
    if (reset) {
      const cl_uint zero = 0;
      queue_.enqueueFillBuffer(status_, zero, 0, sizeof(uint32_t) * kStatusWords);
    }
  } catch (const cl::Error& e) {
    rethrow(e, "reading the device status buffer");
  }
  return s;
}

}  // namespace spmmrt::clx
