// The OpenCL device layer: device listing and selection, the device policy, program builds with
// an in-memory and on-disk cache, named and profiled launches, accounted buffers, and the device
// status buffer (ARCHITECTURE.md practices 6-8 and 10, "Device-specific choices are data").
//
// Namespace spmmrt::clx (not `cl`, which is the C++ bindings' namespace).
//
// Environment: SPMMRT_DEVICE (default selector), SPMMRT_CACHE_DIR (cache root), SPMMRT_DEBUG_SYNC
// (1/0: wait and check after every launch), SPMMRT_BINARY_CACHE (1/0: force our binary cache on
// or off; default off on PoCL). POCL_CACHE_DIR is set to <cache root>/pocl before the first
// OpenCL call of the process (list_devices / Context::create) unless already set.
#ifndef SPMMRT_CL_DEVICE_H
#define SPMMRT_CL_DEVICE_H

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <CL/opencl.hpp>

#include "cl/errors.h"
#include "cl/kernel_sources.h"

namespace spmmrt::clx {

struct DeviceInfo {
  int index = -1;  // global index across platforms (what `--device <n>` takes)
  int platform_index = -1;
  std::string platform, platform_version, name, vendor, driver_version, device_version;
  std::string type;  // "cpu" / "gpu" / "accelerator" / "other"
  unsigned compute_units = 0;
  uint64_t global_mem_bytes = 0, max_alloc_bytes = 0, local_mem_bytes = 0;
  size_t max_work_group_size = 0;
  bool image_support = false, fp64 = false, gl_sharing = false;
  bool kernel_exec_timeout = false;  // a display watchdog is active (CL_DEVICE_KERNEL_EXEC_TIMEOUT_NV)
  std::vector<std::string> extensions_of_interest;  // fp64, gl_sharing, fp16, atomics, ...
  bool is_pocl() const;  // the Portable Computing Language platform
};

// Every device of every platform. Throws DeviceError with install advice when there is no
// OpenCL platform (no ICD installed).
std::vector<DeviceInfo> list_devices();
// A table for `spmmrt devices`.
std::string format_device_table(const std::vector<DeviceInfo>&);

// Whether `name` is one of the space-separated entries of an extension string
// (CL_DEVICE_EXTENSIONS); whole names only, so "cl_khr_gl_sharing" is not found in
// "cl_khr_gl_sharing_foo". DeviceInfo::gl_sharing / fp64 are computed with it.
bool extension_listed(const std::string& extensions, const std::string& name);

// The property list Context::create passes to clCreateContext: {CL_CONTEXT_PLATFORM, platform,
// extra..., 0}. Throws DeviceError when `extra` has an odd length, a 0 key (it would end the list
// early), or sets CL_CONTEXT_PLATFORM itself.
std::vector<cl_context_properties> context_properties(cl_platform_id platform,
                                                      const std::vector<cl_context_properties>& extra);

// Device-specific choices as data: one policy object decides layouts and launch shapes.
struct DevicePolicy {
  bool use_images = false;         // SPMM tables as images (GPUs) or buffers (PoCL emulates images)
  size_t local_size = 64;          // 1-D work-group size for the shading/trace kernels
  std::string bvh_layout = "bvh2"; // the traversal layout
  size_t max_pixels_per_launch = 0;  // one enqueue covers at most this many pixels (watchdogs)
  std::string pipeline = "mega";   // what --pipeline auto picks: "mega" or "wavefront"
  // Wide8 traversal: prefetch each pushed BVH child (-DSPMM_PREFETCH_NODES=1) for scenes of at
  // least this many triangles, whose trees outgrow the caches; 0 = never.
  size_t prefetch_min_triangles = 0;
  // The kernels whose work-items trace rays through divergent loops: the batch trace kernels
  // (kernels/geom/trace.cl) and the wavefront's wf_intersect and wf_occlusion (rays per
  // work-item SPMM_RAYS_PER_ITEM), the megakernel's render_frame (pixels per work-item
  // SPMM_PIXELS_PER_ITEM): work-group size and items per work-item. GPUs: local_size and 1.
  // CPUs (PoCL): groups of one work-item with kCpuTraceItemsPerWorkItem items each, so that
  // PoCL runs no work-item loop around the traversal and keeps its private arrays (the BVH
  // stack) out of per-work-item context arrays indexed by the local id. Against one item per work-item in groups of 64: diffuse rays 1-12%
  // and primary rays 4-13% faster; frames faster than in groups of 16 with one item per
  // work-item in 21 of 24 megakernel scene runs (up to 6.5%) and 12 of 12 wavefront ones (1-5%)
  // (same-process A/B, docs/PERFORMANCE.md, session 13).
  size_t trace_local_size = 64;
  size_t trace_items_per_work_item = 1;
};
constexpr size_t kCpuTraceItemsPerWorkItem = 64;
// The CPU policy's prefetch_min_triangles (2^18): at 1.0-1.1M triangles the prefetch raised the
// diffuse rays' rate by 6-10% and the others' by 1-5%, at 260-280k the diffuse rays' by 4-10%
// (the others within +-2%); at 70k and fewer (trees in the caches) it cost about 2%
// (same-process A/B, docs/PERFORMANCE.md).
constexpr size_t kCpuPrefetchMinTriangles = size_t(1) << 18;
// Whether the Wide8 traversal of a scene of this many triangles prefetches pushed children
// under policy p: the renderer's rule (Variant::prefetch_nodes), also used by perf/.
bool prefetch_bvh_nodes(const DevicePolicy& p, size_t triangles);
DevicePolicy policy_for(const DeviceInfo&);

constexpr size_t kStatusWords = 8;  // == STATUS_WORDS of kernels/common/types.h (static_assert)

class Context {
 public:
  // selector: "" = default (env SPMMRT_DEVICE if set, else the first GPU, else the first
  // device); an integer = global index; "cpu"/"gpu"/"accelerator" = first of that type; anything
  // else = case-insensitive substring of the device name, vendor, platform name or platform
  // version (so "pocl" finds "OpenCL 3.0 PoCL 3.1 ...").
  // Throws DeviceError (no platform; no match, listing the available devices).
  static std::unique_ptr<Context> create(const std::string& selector);
  // Same, with extra context properties (key, value pairs, no terminating 0) appended after
  // CL_CONTEXT_PLATFORM: e.g. {CL_GL_CONTEXT_KHR, glx_context, CL_GLX_DISPLAY_KHR, x_display}
  // for a context that shares objects with an OpenGL context (cl_khr_gl_sharing, OpenCL 1.2
  // extension spec section 9.6.4). Throws DeviceError on a malformed list (see
  // context_properties) or when the device rejects it (e.g. the GL context lives on another
  // device).
  static std::unique_ptr<Context> create(const std::string& selector,
                                         const std::vector<cl_context_properties>& extra_properties);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const DeviceInfo& info() const { return info_; }
  const DevicePolicy& policy() const { return policy_; }
  void set_policy(const DevicePolicy& p) { policy_ = p; }  // CLI overrides; default policy_for()
  cl::Context& context() { return context_; }
  cl::CommandQueue& queue() { return queue_; }  // in order, CL_QUEUE_PROFILING_ENABLE
  cl::Device& device() { return device_; }
  // True when the context was created with CL_GL_CONTEXT_KHR among its properties.
  bool shares_gl() const { return shares_gl_; }

  // Kernel sources: "" = embedded at build time (default), else a directory on disk.
  void set_kernel_dir(const std::string& dir);
  const std::string& kernel_dir() const { return kernel_dir_; }
  // On-disk program cache directory; default $SPMMRT_CACHE_DIR, else $XDG_CACHE_HOME/spmmrt,
  // else ~/.cache/spmmrt. "" disables our on-disk cache (the in-memory cache stays; on PoCL,
  // PoCL's own cache, fixed at process start, stays too).
  void set_cache_dir(const std::string& dir);
  const std::string& cache_dir() const { return cache_dir_; }
  void set_quiet(bool q) { quiet_ = q; }
  // Which persistent program cache serves this device: "binaries" (our CL_PROGRAM_BINARIES files
  // under cache_dir()/programs), "pocl" (PoCL's own cache, POCL_CACHE_DIR, default
  // cache_dir()/pocl when the process started without one) or "memory" (none persistent).
  // PoCL defaults to "pocl": reading binaries back costs it a second compile of every kernel
  // (measured in tests/cl/README.md); SPMMRT_BINARY_CACHE=1/0 forces the choice at create().
  std::string cache_mode() const;
  // Wait and check after every launch (default: debug builds or SPMMRT_DEBUG_SYNC=1).
  void set_debug_sync(bool on) { debug_sync_ = on; }
  bool debug_sync() const { return debug_sync_; }

  struct BuildReport {
    double ms = 0;       // wall time of build()
    bool cached = false; // served without a cold compile
    std::string cache_kind;  // "memory" / "disk" (our CL_PROGRAM_BINARIES) / "pocl" / "none"
    std::string key;         // hex hash of resolved source + options + device + driver
    std::string log;         // compiler log of a successful build (warnings), may be empty
  };
  // Not thread-safe: one thread drives a Context.
  // Builds kernels/<main_file> with `defines` ("NAME", "NAME=VALUE" become -D options; entries
  // starting with '-' are passed as they are). Throws KernelSourceError (resolution) or
  // BuildError (what() = full build log, locations as original file:line).
  cl::Program build(const std::string& main_file, const std::vector<std::string>& defines,
                    BuildReport* report = nullptr);
  // Same for a main source given as text; includes resolve against the kernel tree in use.
  cl::Program build_source(const std::string& virtual_name, const std::string& text,
                           const std::vector<std::string>& defines, BuildReport* report = nullptr);

  // cl::Kernel for `name`; DeviceError listing the program's kernels when there is none.
  cl::Kernel kernel(const cl::Program& program, const std::string& name);

  // The ONLY launch path: named and profiled. An empty global range launches nothing. In debug builds (NDEBUG undefined) or with
  // SPMMRT_DEBUG_SYNC=1 it waits after each launch and throws DeviceError naming the stage.
  void enqueue(const std::string& name, cl::Kernel& k, const cl::NDRange& global,
               const cl::NDRange& local = cl::NullRange);
  void finish();  // waits and folds completed events into the stage times

  struct StageTime {
    std::string name;
    uint64_t launches = 0;
    double total_ms = 0;  // device time, CL_PROFILING_COMMAND_START..END
    double last_ms = 0;
  };
  // Per stage name in first-launch order; folds events that have completed (does not wait:
  // call finish() first for exact totals).
  std::vector<StageTime> stage_times();
  void reset_stage_times();

  // Buffers: named, bytes accounted. A zero-byte request allocates a small placeholder (OpenCL
  // forbids empty buffers) and is accounted as 0. alloc() zero-fills.
  cl::Buffer upload(const std::string& name, const void* data, size_t bytes,
                    cl_mem_flags flags = CL_MEM_READ_ONLY);
  cl::Buffer alloc(const std::string& name, size_t bytes, cl_mem_flags flags = CL_MEM_READ_WRITE);
  cl::Image2D upload_image2d(const std::string& name, const cl::ImageFormat& format, size_t w,
                             size_t h, const void* data);
  cl::Image3D upload_image3d(const std::string& name, const cl::ImageFormat& format, size_t w,
                             size_t h, size_t d, const void* data);
  struct BufferRecord {
    std::string name;
    size_t bytes = 0;
  };
  std::vector<BufferRecord> buffers() const;  // latest size per name, first-seen order
  size_t buffer_bytes() const;                // sum of buffers()

  // Device status buffer (kStatusWords uints, STATUS_* of kernels/common/types.h); kernels
  // atomically count failures into it. Zeroed at creation.
  cl::Buffer& status_buffer() { return status_; }
  std::array<uint32_t, kStatusWords> read_status(bool reset);

  // Rounds n up to a multiple of m (global sizes must be multiples of the local size in 1.2).
  static size_t round_up(size_t n, size_t m) { return m == 0 ? n : (n + m - 1) / m * m; }
  // The global size of a launch over n items that takes per_item consecutive items per
  // work-item (the traversal kernels' SPMM_RAYS_PER_ITEM / SPMM_PIXELS_PER_ITEM) in work-groups
  // of local: ceil(n / per_item) work-items, rounded up to whole work-groups.
  static size_t items_global_size(size_t n, size_t per_item, size_t local) {
    return round_up((n + per_item - 1) / per_item, local);
  }

 private:
  Context() = default;
  cl::Program build_resolved(const std::string& label, const ResolvedSource& src,
                             const std::vector<std::string>& defines, BuildReport* report);
  void fold_events(bool wait);
  void account(const std::string& name, size_t bytes);
  [[noreturn]] void rethrow(const cl::Error& e, const std::string& what) const;
  // Allocation failures: a request beyond the device's largest allocation, and the rethrow of
  // an allocation error (out of memory named with the device's memory and what is allocated).
  void check_alloc_size(const std::string& what, size_t bytes) const;
  [[noreturn]] void rethrow_alloc(const cl::Error& e, const std::string& what) const;

  DeviceInfo info_;
  DevicePolicy policy_;
  cl::Platform platform_;
  cl::Device device_;
  cl::Context context_;
  cl::CommandQueue queue_;
  cl::Buffer status_;
  std::string kernel_dir_;
  std::string cache_dir_;
  bool quiet_ = false;
  bool debug_sync_ = false;
  bool use_binary_cache_ = true;  // false on PoCL: its own cache serves (see device.cpp)
  bool shares_gl_ = false;

  std::map<std::string, cl::Program> programs_;  // in-memory cache by key

  struct Pending {
    size_t stage;
    cl::Event event;
  };
  std::vector<Pending> pending_;
  std::vector<StageTime> stages_;
  std::map<std::string, size_t> stage_index_;

  std::vector<BufferRecord> buffers_;
  std::map<std::string, size_t> buffer_index_;
};

// Checked-call helper: runs `call` (an OpenCL C++ bindings expression) and converts cl::Error
// into DeviceError naming the call, the error code name and the place.
#define SPMMRT_CL_CHECK(call)                                                            \
  do {                                                                                   \
    try {                                                                                \
      call;                                                                              \
    } catch (const cl::Error& spmmrt_cl_err_) {                                          \
      throw ::spmmrt::clx::DeviceError(::spmmrt::clx::describe_cl_error(               \
          spmmrt_cl_err_, #call, __FILE__, __LINE__));                                   \
    }                                                                                    \
  } while (0)

// "<what> failed: <call>: CL_OUT_OF_RESOURCES (-5) at file:line" plus advice for memory errors.
std::string describe_cl_error(const cl::Error& e, const std::string& what, const char* file,
                              int line);

}  // namespace spmmrt::clx

#endif
