// Binned SAH BVH builder (Wald 2007, "On fast Construction of SAH-based Bounding Volume
// Hierarchies", Section 3: centroid binning, SAH evaluated at the bin boundaries), with the
// surface-area heuristic of MacDonald & Booth 1990 (C_trav = C_isect = 1).
#include "bvh/bvh.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>

#include "scene/scene.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace spmmrt {

// Device layouts: sizes and alignment as kernels/geom/bvh.h assumes (float4 members only).
static_assert(sizeof(BvhNode2) == 64 && alignof(BvhNode2) == 16, "BvhNode2 layout");
static_assert(sizeof(BvhTri) == 40 && alignof(BvhTri) == 4, "BvhTri layout");
static_assert(sizeof(Hit) == 16, "Hit layout (float build)");
static_assert(sizeof(BvhNode8) == 224 && alignof(BvhNode8) == 32, "BvhNode8 layout (float8 = 32 B)");
static_assert(offsetof(BvhNode8, lane) == 192, "BvhNode8 fields");
static_assert(sizeof(BvhTri4) == 160 && alignof(BvhTri4) == 16 && offsetof(BvhTri4, id) == 144, "BvhTri4 layout");

namespace {

struct Box {
  glm::vec3 lo{std::numeric_limits<float>::infinity()};
  glm::vec3 hi{-std::numeric_limits<float>::infinity()};
  void grow(const glm::vec3& p) { lo = glm::min(lo, p); hi = glm::max(hi, p); }
  void grow(const Box& b) { lo = glm::min(lo, b.lo); hi = glm::max(hi, b.hi); }
  bool empty() const { return !(lo.x <= hi.x); }
  float area() const {
    if (empty()) return 0.f;
    glm::vec3 e = hi - lo;
    return 2.f * (e.x * e.y + e.y * e.z + e.z * e.x);
  }
};

// 4-float SIMD through the GCC/Clang vector extension (SSE on x86-64, NEON on arm64): the
// binning and partition loops below are bound by these min/max updates.
typedef float v4 __attribute__((vector_size(16)));
typedef int i4 __attribute__((vector_size(16)));
inline v4 vmin(v4 a, v4 b) { return a < b ? a : b; }
// Whether a <= b in x, y and z.
inline bool all_le(v4 a, v4 b) { return a[0] <= b[0] && a[1] <= b[1] && a[2] <= b[2]; }
inline v4 vmax(v4 a, v4 b) { return a > b ? a : b; }
inline v4 vsplat(float x) { return v4{x, x, x, x}; }
const v4 kPosInf = vsplat(std::numeric_limits<float>::infinity());
const v4 kNegInf = vsplat(-std::numeric_limits<float>::infinity());

// Box in SIMD form (w lanes ignored).
struct VBox {
  v4 lo = kPosInf, hi = kNegInf;
  void grow(v4 l, v4 h) { lo = vmin(lo, l); hi = vmax(hi, h); }
  void grow(const VBox& b) { grow(b.lo, b.hi); }
  // Half the surface area (the SAH only compares ratios); 0 for an empty box.
  float half_area() const {
    v4 e = hi - lo;
    return e[0] >= 0.f ? e[0] * e[1] + e[1] * e[2] + e[2] * e[0] : 0.f;
  }
};

// Half the surface areas of three non-empty boxes, as one vector (lane a = box a, lane 3 = 0):
// the expression of VBox::half_area, lane by lane.
inline v4 half_areas3(const VBox b[3]) {
  const v4 e0 = b[0].hi - b[0].lo, e1 = b[1].hi - b[1].lo, e2 = b[2].hi - b[2].lo;
  const v4 ex = {e0[0], e1[0], e2[0], 0.f}, ey = {e0[1], e1[1], e2[1], 0.f}, ez = {e0[2], e1[2], e2[2], 0.f};
  return ex * ey + ey * ez + ez * ex;
}

// One reference per triangle: its box, the triangle id in hi.w (bits). Centroids are taken as
// lo + hi (twice the centroid: the factor cancels in the bin mapping). The id lane is masked
// off before any arithmetic: small ids are subnormal floats, and subnormal operands cost a
// microcode assist per instruction on x86.
const i4 kXyzMask = {-1, -1, -1, 0};
struct alignas(16) Ref {
  v4 lo, hi_id;
  uint32_t id() const { uint32_t u; float w = hi_id[3]; std::memcpy(&u, &w, 4); return u; }
  v4 hi() const { return (v4)((i4)hi_id & kXyzMask); }
  v4 c2() const { return lo + hi(); }
};

// Binary build node. Trivial (no initialisers): the pool of 2N - 1 is allocated untouched and
// every field is written by Builder::build.
struct BNode {
  float lo[3], hi[3];   // box
  uint32_t kid[2];      // child indices in the node pool (inner nodes)
  uint32_t start, count;  // leaf range in refs (count > 0 only for leaves)
  uint32_t size;        // triangles in the subtree: refs[start, start + size)
  float cost;           // SAH cost of the subtree relative to its box (C_trav = C_isect = 1)
  float sah;            // the same in the build's cost units (C_isect per block of sah_block)
  float area;           // surface area of the box
  Box box() const {
    Box b;
    b.lo = glm::vec3(lo[0], lo[1], lo[2]);
    b.hi = glm::vec3(hi[0], hi[1], hi[2]);
    return b;
  }
};
static_assert(std::is_trivially_default_constructible<BNode>::value, "BNode pool is left uninitialised");

// The references and the node pool: left uninitialised, on huge pages when large (UninitAllocator).
using Refs = std::vector<Ref, UninitAllocator<Ref>>;
using NodePool = std::vector<BNode, UninitAllocator<BNode>>;

// Below this depth the SAH split is used; beyond it object-median splits bound the depth
// (<= kMedianDepth + log2(N) levels), so the 64-entry traversal stack cannot overflow.
constexpr int kMedianDepth = 30;
// References of at least this fraction of the root box's half area, at most kBigRefsMax of
// them, are binned by every sampled node they may belong to (Builder::big).
constexpr float kBigRefArea = 1.f / 4096.f;
constexpr size_t kBigRefsMax = 4096;
constexpr size_t kParallelMin = 4096;       // subtrees at least this large may be another thread's task
                                            // (or N / 8 in meshes under 32k triangles)
constexpr size_t kParallelTreeMin = 4096;   // smaller meshes: the binary tree on one thread
constexpr size_t kParallelMeshMin = 32768;  // smaller meshes: flattening and the triangles on one thread
constexpr int kMaxBins = 64;
// Wide8 meshes of fewer triangles keep sah_block 1 by default: their tree is a node or two with
// lanes to spare, which separate large triangles better than shared blocks do (the built-in
// 32-triangle Cornell box rendered 13-29% slower with blocks of four; the 4,410-triangle shared
// one did not).
constexpr size_t kBlockSahMin = 1024;
constexpr float kMaxCoordinate = 1e37f;  // |x| above this is rejected (sums of 4 stay finite)

// Maps twice-centroids to bins along all three axes at once: bin = (c2 - lo) * scale, clamped.
struct BinMap {
  v4 lo, scale;
  int last;
  i4 bins(v4 c2) const {
    v4 f = (c2 - lo) * scale;
    f = f > 0.f ? f : 0.f;  // also maps NaN to bin 0: never a negative index
    i4 b = __builtin_convertvector(f, i4);
    i4 l = {last, last, last, last};
    return b < l ? b : l;
  }
};

// Worker threads kept for the life of the process: starting a std::thread cost about 50-100 us,
// a tenth of the build of a mesh of a few thousand triangles, so such meshes were built on one
// thread. A job never waits for a worker: one is started when none is idle, so jobs of
// concurrent builds (or of two groups of one build) run at once, as separate threads did.
class WorkerPool {
 public:
  static WorkerPool& get() {
    static WorkerPool pool;
    return pool;
  }
  // Throws (leaving the pool as it was) when the job cannot be queued or no thread can start.
  void submit(std::function<void()> job) {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) throw std::logic_error("build_bvh: worker pool used during shutdown");
    if (idle_ > 0) {
      jobs_.push_back(std::move(job));
      --idle_;  // reserved for this job: a second submit before it wakes starts another worker
      cv_.notify_one();
      return;
    }
    workers_.reserve(workers_.size() + 1);  // so that emplace_back below only starts the thread
    jobs_.push_back(std::move(job));
    try {
      workers_.emplace_back([this] { loop(); });  // std::system_error when no thread can start
    } catch (...) {
      jobs_.pop_back();
      throw;
    }
  }
  // At exit (static destruction): no build may run then (a build from another static destructor
  // or a detached thread would find the pool gone; submit throws while it stops).
  ~WorkerPool() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : workers_) t.join();
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stop_
      std::function<void()> job = std::move(jobs_.front());
      jobs_.pop_front();
      lock.unlock();
      job();  // does not throw (ThreadGroup catches)
      job = nullptr;
      lock.lock();
      ++idle_;
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> workers_;
  int idle_ = 0;  // workers waiting and not yet reserved by a submit
  bool stop_ = false;
};

// Jobs on the worker pool that are always joined (also when the code that started them throws),
// and whose first exception is rethrown by join(): a failure in a builder thread (say bad_alloc
// on a huge mesh) becomes an exception of build_bvh, never std::terminate.
class ThreadGroup {
 public:
  ~ThreadGroup() { wait(); }
  // f's captures are destroyed after the job has signalled the group, which may then be gone:
  // capture references and trivially destructible values only.
  template <class F>
  void run(F f) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++running_;
    }
    try {
      submit(f);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu_);
      --running_;
      throw;
    }
  }
  void join() {
    wait();
    if (error_) std::rethrow_exception(error_);
  }

 private:
  template <class F>
  void submit(const F& f) {
    WorkerPool::get().submit([this, f] {
      std::exception_ptr e;
      try {
        f();
      } catch (...) {
        e = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mu_);
      if (e && !error_) error_ = e;
      if (--running_ == 0) done_.notify_all();  // under the lock: the group may go right after
    });
  }
  void wait() {
    std::unique_lock<std::mutex> lock(mu_);
    done_.wait(lock, [this] { return running_ == 0; });
  }
  std::mutex mu_;
  std::condition_variable done_;
  int running_ = 0;
  std::exception_ptr error_;
};

// A subtree to build: refs[start, start + count) with its box and centroid (lo + hi) box, into
// the node slot `self` (reserved by the parent, so that any thread can build it).
struct Task {
  uint32_t self, start, count;
  int depth;
  VBox box, cbox;
};

// Top-down build on `threads` threads. The right child of every large node becomes a task in a
// shared deque while its builder goes on with the left child; idle threads take the oldest
// (largest) task from the front. Node slots come from per-task blocks of the pool (one atomic
// per block instead of per node: the two threads' node counter was a contended cache line). A
// subtree's SAH cost is set when its builder returns, except above children built by another
// task: those nodes are finished afterwards, deepest first.
struct Builder {
  Refs& refs;
  int max_leaf;
  uint32_t bin_sample = 0;  // BvhBuildOptions::bin_sample
  std::vector<Ref> big;     // the mesh's large references, when nodes are sampled (build)
  // The SAH's intersection cost is paid per block of 2^block_shift triangles (Wide8: the
  // four-wide leaf test, as Embree's sahBlockSize; BVH2: one triangle at a time).
  uint32_t block_shift = 0;
  // Blocks of n triangles: n a uint32_t, or an i4 of counts (the sweep's three axes).
  template <class N>
  N blocks(N n) const {
    return (n + int((1u << block_shift) - 1)) >> int(block_shift);
  }
  int bins;
  int threads;
  size_t parallel_min;            // subtrees at least this large may be another thread's task
  size_t capacity;                // 2N - 1 nodes plus one partly used block per task
  NodePool pool;
  std::atomic<uint32_t> used{1};  // slot 0 is the root
  static constexpr uint32_t kBlock = 256;
  struct Slots {
    uint32_t next = 0, end = 0;
  };
  std::vector<std::pair<int, uint32_t>> pending;  // (depth, node) whose cost waits (under mu)
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Task> tasks;
  int busy = 0;  // threads holding a task (under mu)
  bool failed = false;  // a task threw: everybody stops (under mu)
  std::exception_ptr error;  // its exception (under mu)
  // Tasks are limited to N / parallel_min (beyond, subtrees are built inline; the tree does not
  // change), so the last, partly used block of each task fits the pool's spare blocks.
  std::atomic<int64_t> spawn_budget;

  Builder(Refs& r, int leaf, uint32_t shift, int nbins, int nthreads)
      : refs(r), max_leaf(leaf), block_shift(shift), bins(nbins), threads(nthreads),
        parallel_min(std::max<size_t>(1, std::min(kParallelMin, r.size() / 8))),
        capacity(2 * r.size() + (r.size() / parallel_min + 2) * kBlock),
        pool(capacity),
        spawn_budget(int64_t(r.size() / parallel_min)) {}

  // Two consecutive slots for the children of a node.
  uint32_t reserve2(Slots& sl) {
    if (sl.next + 2 > sl.end) {
      sl.next = used.fetch_add(kBlock, std::memory_order_relaxed);
      sl.end = sl.next + kBlock;
      // Cannot happen with the spawn budget; checked so that a mistake is an exception, not a
      // write past the pool.
      if (sl.end > capacity) throw std::logic_error("build_bvh: node pool exhausted");
    }
    sl.next += 2;
    return sl.next - 2;
  }

  void set_cost(BNode& n) const {
    const BNode &l = pool[n.kid[0]], &r = pool[n.kid[1]];
    const float a = 0.5f * n.area;
    auto subtree = [&](float lc, float rc) {
      return a > 0.f ? 1.f + 0.5f * (l.area * lc + r.area * rc) / a : 1.f + std::max(lc, rc);
    };
    n.cost = subtree(l.cost, r.cost);
    n.sah = subtree(l.sah, r.sah);
  }

  // Builds the tree over all references; returns the root's node index (0).
  uint32_t run(const VBox& box, const VBox& cbox) {
    const uint32_t root = 0;
    tasks.push_back({root, 0, uint32_t(refs.size()), 0, box, cbox});
    {
      ThreadGroup helpers;
      // No more helpers than tasks can exist (the spawn budget): on many cores a small mesh
      // would otherwise wake a thread per core for a handful of tasks.
      const int64_t helpers_n = std::min<int64_t>(threads - 1, spawn_budget.load());
      for (int64_t t = 0; t < helpers_n; ++t) helpers.run([this] { work(); });
      work();
      helpers.join();
    }
    if (error) std::rethrow_exception(error);
    // The costs that waited for another task's subtree, deepest first.
    std::sort(pending.begin(), pending.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    for (const auto& p : pending) set_cost(pool[p.second]);
    return root;
  }

  void work() {
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      cv.wait(lock, [this] { return failed || !tasks.empty() || busy == 0; });
      if (failed || tasks.empty()) break;  // a failure, or nothing queued and nobody left to queue more
      Task t = tasks.front();
      tasks.pop_front();
      ++busy;
      lock.unlock();
      try {
        Slots sl;
        build(t, sl);
      } catch (...) {
        lock.lock();
        if (!failed) error = std::current_exception();
        failed = true;
        --busy;
        cv.notify_all();
        break;
      }
      lock.lock();
      --busy;
      if (busy == 0 && tasks.empty()) cv.notify_all();
    }
  }

  void spawn(const Task& t) {
    {
      std::lock_guard<std::mutex> lock(mu);
      tasks.push_back(t);
    }
    cv.notify_one();
  }

  // Returns whether the subtree's cost is final (false: a descendant is another task's).
  bool build(const Task& t, Slots& sl) {
    const uint32_t self = t.self, start = t.start, count = t.count;
    const int depth = t.depth;
    const VBox &box = t.box, &cbox = t.cbox;
    BNode& node = pool[self];
    for (int a = 0; a < 3; ++a) {
      node.lo[a] = box.lo[a];
      node.hi[a] = box.hi[a];
    }
    node.kid[0] = node.kid[1] = 0;
    node.area = 2.f * box.half_area();
    node.start = start;
    node.size = count;
    node.count = 0;
    auto make_leaf = [&] {
      node.count = count;
      node.cost = float(count);
      node.sah = float(blocks(count));
      return true;
    };
    if (count == 1) return make_leaf();
    const float leaf_cost = float(blocks(count));  // C_isect * blocks(N)
    // A leaf without binning where no split can be cheaper. Every split's SAH term
    // A_L b(n_L) + A_R b(n_R) (b = blocks) is at least the sum of the references' own box areas
    // divided by the block size (a child's box contains each of its references' boxes, and
    // b(n) >= n / block), and at least the largest of them (both sides pay one block or more),
    // so 1 + bound / A bounds the split cost from below. The margin keeps the decision the
    // binned one would take despite rounding (the bound and the binned cost round differently).
    // Most nodes of 2-4 triangles end here (all of them for blocks of 4): they were binned and
    // then made leaves anyway, at 300-400 cycles each.
    if (count <= uint32_t(max_leaf) && depth < kMedianDepth) {
      float sum = 0.f, largest = 0.f;  // sum of the areas / block (scaled per term: stays finite)
      const float per_block = 1.f / float(1u << block_shift);
      for (uint32_t i = start; i < start + count; ++i) {
        VBox b;
        b.grow(refs[i].lo, refs[i].hi());
        const float ai = b.half_area();
        sum += ai * per_block;  // ai / 2^block_shift, exactly as ldexp (one rounding)
        largest = std::max(largest, ai);
      }
      const float bound = std::max(sum, largest);
      const float a = box.half_area();
      // A box of zero area (degenerate triangles on a line or a point): the SAH cannot tell the
      // splits apart, so the node is a leaf.
      if (!(a > 0.f) || leaf_cost <= 1.f + 0.9999f * bound / a) return make_leaf();
    }
    // Best SAH split over all axes (bin boundaries).
    int best_axis = -1, best_split = 0;
    float best_cost = std::numeric_limits<float>::infinity();
    // Small nodes get fewer bins (at most one per reference, at least 4): the fixed cost of
    // clearing and sweeping the bins dominated the many small nodes near the leaves.
    const int nb = int(std::min<uint32_t>(uint32_t(bins), std::max<uint32_t>(4u, count)));
    BinMap map;
    map.lo = cbox.lo;
    map.last = nb - 1;
    v4 ext = cbox.hi - cbox.lo;
    for (int a = 0; a < 4; ++a) {
      const float sc = (a < 3 && ext[a] > 0.f) ? float(nb) / ext[a] : 0.f;
      map.scale[a] = std::isfinite(sc) ? sc : 0.f;  // a subnormal extent: no split on that axis
    }
    if (depth < kMedianDepth) {
      // Large nodes: two interleaved bin sets, because consecutive references of a mesh often
      // fall into the same bin and one set would serialise the min/max updates on
      // store-to-load latency. Small nodes: one set (less to clear and sweep).
      const int sets = count >= 256 ? 2 : 1;
      struct Bin { v4 lo, hi; };
      Bin bin[2][3][kMaxBins];
      uint32_t cnt[2][3][kMaxBins];
      // Nodes of at least 16 x bin_sample references bin every stride-th one (about bin_sample
      // of them), each counted as stride references: binning these nodes reads the references
      // from memory, and the split of a large node is well estimated from a regular sample (the
      // partition below is exact).
      const Ref* r = refs.data() + start;
      const uint32_t stride = bin_sample > 0 && count >= 16 * bin_sample ? count / bin_sample : 1;
      for (int s = 0; s < sets; ++s)
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < nb; ++b) {
            bin[s][a][b].lo = kPosInf;
            bin[s][a][b].hi = kNegInf;
            cnt[s][a][b] = 0;
          }
      auto add = [&](int s, const Ref& q, uint32_t weight) {
        i4 b = map.bins(q.c2());
        const v4 hi = q.hi();
        for (int a = 0; a < 3; ++a) {
          Bin& x = bin[s][a][b[a]];
          x.lo = vmin(x.lo, q.lo);
          x.hi = vmax(x.hi, hi);
          cnt[s][a][b[a]] += weight;
        }
      };
      uint32_t i = 0, binned = 0;
      if (sets == 2)
        for (; i + stride < count; i += 2 * stride, binned += 2 * stride) {
          add(0, r[i], stride);
          add(1, r[i + stride], stride);
        }
      for (; i < count; i += stride, binned += stride) add(0, r[i], stride);
      // A sample misses the few large triangles that can shape a node: the walls of a room
      // around a million small ones, whose top splits were then chosen as if the walls were not
      // there (the bunny grid's tree: +16% SAH against Embree's). So a sampled node also bins
      // the mesh's large references (`big`, once each) whose centroids lie in its centroid box:
      // a superset of those it holds, since the partitions split centroids by monotone bin
      // indices, so a centroid outside the node's region is outside its centroid box.
      if (stride > 1)
        for (const Ref& q : big) {
          const v4 c = q.c2();
          if (!all_le(cbox.lo, c) || !all_le(c, cbox.hi)) continue;
          add(0, q, 1);
          ++binned;
        }
      if (sets == 2)
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < nb; ++b) {
            bin[0][a][b].lo = vmin(bin[0][a][b].lo, bin[1][a][b].lo);
            bin[0][a][b].hi = vmax(bin[0][a][b].hi, bin[1][a][b].hi);
            cnt[0][a][b] += cnt[1][a][b];
          }
      // The SAH sweeps of the three axes at once, lane a = axis a (Wald 2007, Section 3: the
      // cost at each bin boundary from prefix and suffix boxes). Same arithmetic, in the same
      // order, as one axis at a time, so the same split is chosen: the first boundary of least
      // cost per axis, the lowest axis among equals. It was a third of a small node's time.
      const Bin* b0 = bin[0][0];
      const Bin* b1 = bin[0][1];
      const Bin* b2 = bin[0][2];
      auto counts = [&](int b) { return i4{int(cnt[0][0][b]), int(cnt[0][1][b]), int(cnt[0][2][b]), 0}; };
      auto cost_units = [&](i4 n) { return __builtin_convertvector(blocks(n), v4); };
      v4 right_cost[kMaxBins];
      {
        VBox acc[3];
        i4 n = {0, 0, 0, 0};
        for (int b = nb - 1; b > 0; --b) {
          acc[0].grow(b0[b].lo, b0[b].hi);
          acc[1].grow(b1[b].lo, b1[b].hi);
          acc[2].grow(b2[b].lo, b2[b].hi);
          n += counts(b);
          right_cost[b] = half_areas3(acc) * cost_units(n);
        }
      }
      const i4 axis_ok = i4{map.scale[0] > 0.f ? -1 : 0, map.scale[1] > 0.f ? -1 : 0, map.scale[2] > 0.f ? -1 : 0, 0};
      const i4 all = {int(binned), int(binned), int(binned), int(binned)};
      v4 best = kPosInf;
      i4 best_b = {0, 0, 0, 0};
      VBox acc[3];
      i4 n = {0, 0, 0, 0};
      for (int b = 0; b < nb - 1; ++b) {
        acc[0].grow(b0[b].lo, b0[b].hi);
        acc[1].grow(b1[b].lo, b1[b].hi);
        acc[2].grow(b2[b].lo, b2[b].hi);
        n += counts(b);
        const v4 c = half_areas3(acc) * cost_units(n) + right_cost[b + 1];
        const i4 better = axis_ok & (n != 0) & (n != all) & (c < best);
        best = better ? c : best;
        best_b = better ? i4{b + 1, b + 1, b + 1, b + 1} : best_b;
      }
      for (int a = 0; a < 3; ++a)
        if (best[a] < best_cost) {
          best_cost = best[a];
          best_axis = a;
          best_split = best_b[a];
        }
    }
    const float area = box.half_area();
    const float split_cost = area > 0.f ? 1.f + best_cost / area : best_cost;  // C_trav + SAH
    if (count <= uint32_t(max_leaf) && (best_axis < 0 || leaf_cost <= split_cost)) return make_leaf();

    // Partition, then the children's boxes and centroid boxes.
    VBox lb, lc, rb, rc;
    uint32_t mid;
    if (best_axis >= 0) {
      // Branch-free block partition (Edelkamp & Weiss 2019, "BlockQuicksort: Avoiding Branch
      // Mispredictions in Quicksort"): the sides of B references at a time are computed from
      // each end without branches, the offsets of the misplaced ones recorded, and those swapped
      // in pairs: Hoare's pairs (the k-th misplaced reference from the left with the k-th from
      // the right), so the order is Hoare's but for the last 2 B or fewer, and the trees came
      // out the same. The branches of the loop it replaced were the builder's hottest
      // instructions (bunny tree -15%, sphere -7%).
      Ref* r = refs.data();
      uint32_t i = start, j = start + count;
      auto left = [&](const Ref& q) { return map.bins(q.c2())[best_axis] < best_split; };
      constexpr uint32_t B = 32;
      // Offsets (t = 0 .. B - 1 of at(t)) of the block's references on the wrong side; returns
      // their number.
      auto misplaced = [&](uint8_t* off, bool belongs_left, auto at) {
        uint32_t n = 0;
        for (uint32_t t = 0; t < B; ++t) {
          off[n] = uint8_t(t);
          n += left(at(t)) != belongs_left;
        }
        return n;
      };
      uint8_t off_l[B], off_r[B];
      uint32_t miss_l = 0, miss_r = 0, first_l = 0, first_r = 0;  // pending offsets of each block
      while (j - i >= 2 * B) {
        if (miss_l == 0) {
          first_l = 0;
          miss_l = misplaced(off_l, true, [&](uint32_t t) -> const Ref& { return r[i + t]; });
        }
        if (miss_r == 0) {
          first_r = 0;
          miss_r = misplaced(off_r, false, [&](uint32_t t) -> const Ref& { return r[j - 1 - t]; });
        }
        const uint32_t m = std::min(miss_l, miss_r);
        for (uint32_t k = 0; k < m; ++k) std::swap(r[i + off_l[first_l + k]], r[j - 1 - off_r[first_r + k]]);
        miss_l -= m;
        miss_r -= m;
        first_l += m;
        first_r += m;
        if (miss_l == 0) i += B;
        if (miss_r == 0) j -= B;
      }
      {
        // The rest (under two blocks, one of them possibly partly swapped) also without
        // branches: through a copy, each reference stored at the next free slot of its side.
        Ref tmp[2 * B];
        const uint32_t n = j - i;
        std::copy(r + i, r + j, tmp);
        for (uint32_t k = 0; k < n; ++k) {
          const bool f = left(tmp[k]);
          r[f ? i : j - 1] = tmp[k];
          i += f;
          j -= !f;
        }
      }
      mid = i;
    } else {
      // No SAH split (all centroids equal, or depth cap): object median on the widest axis.
      int axis = (ext[0] >= ext[1] && ext[0] >= ext[2]) ? 0 : (ext[1] >= ext[2] ? 1 : 2);
      mid = start + count / 2;
      std::nth_element(refs.begin() + start, refs.begin() + mid, refs.begin() + start + count,
                       [axis](const Ref& a, const Ref& b) { return a.c2()[axis] < b.c2()[axis]; });
    }
    // One pass per side, without branches.
    auto grow = [this](uint32_t from, uint32_t to, VBox& box_out, VBox& cbox_out) {
      VBox b, c;
      for (uint32_t k = from; k < to; ++k) {
        const v4 c2 = refs[k].c2();
        b.grow(refs[k].lo, refs[k].hi());
        c.grow(c2, c2);
      }
      box_out = b;
      cbox_out = c;
    };
    grow(start, mid, lb, lc);
    grow(mid, start + count, rb, rc);
    const uint32_t nl = mid - start, nr = count - nl;
    const uint32_t kl = reserve2(sl), kr = kl + 1;
    node.kid[0] = kl;
    node.kid[1] = kr;
    const Task left{kl, start, nl, depth + 1, lb, lc}, right{kr, mid, nr, depth + 1, rb, rc};
    bool final_cost;
    if (threads > 1 && nr >= parallel_min && spawn_budget.fetch_sub(1, std::memory_order_relaxed) > 0) {
      spawn(right);
      build(left, sl);
      final_cost = false;
    } else {
      const bool fl = build(left, sl);
      final_cost = build(right, sl) && fl;
    }
    if (final_cost) {
      set_cost(pool[self]);
    } else {
      std::lock_guard<std::mutex> lock(mu);
      pending.push_back({depth, self});
    }
    return final_cost;
  }
};

float4 f4(const glm::vec3& v, uint32_t w) {
  float4 r;
  r.x = v.x; r.y = v.y; r.z = v.z;
  std::memcpy(&r.w, &w, 4);
  return r;
}

// Exactly zero area (collinear or coincident vertices): the edge differences are exact in
// double for vertices of similar magnitude, the products below are exact, so the cross product
// is zero exactly when the float triangle is degenerate.
bool zero_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  glm::dvec3 e1 = glm::dvec3(b) - glm::dvec3(a), e2 = glm::dvec3(c) - glm::dvec3(a);
  glm::dvec3 n = glm::cross(e1, e2);
  return n.x == 0.0 && n.y == 0.0 && n.z == 0.0;
}

}  // namespace

void* large_allocate(size_t bytes) {
  const size_t size = (bytes + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
  if (size < bytes) throw std::bad_alloc();
  void* p = std::aligned_alloc(kHugePageBytes, size);
  if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  madvise(p, size, MADV_HUGEPAGE);  // advice only: without THP the pages stay 4 KiB
#endif
  return p;
}

void large_deallocate(void* p, size_t) noexcept { std::free(p); }

BvhTri make_bvh_tri(const std::vector<glm::vec3>& pos, const glm::uvec3& t, uint32_t id) {
  const glm::vec3& a = pos[t.x];
  const bool degenerate = zero_area(a, pos[t.y], pos[t.z]);
  const glm::vec3& b = degenerate ? a : pos[t.y];
  const glm::vec3& c = degenerate ? a : pos[t.z];
  BvhTri r;
  const float p[9] = {a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z};
  std::memcpy(r.p, p, sizeof(p));
  r.id = id;
  return r;
}

void bvh_tri4_set(BvhTri4& b, int j, const BvhTri& t) {
  auto lane = [j](float4& v) -> float& { return j == 0 ? v.x : j == 1 ? v.y : j == 2 ? v.z : v.w; };
  for (int c = 0; c < 9; ++c) lane(b.p[c]) = t.p[c];
  (j == 0 ? b.id.x : j == 1 ? b.id.y : j == 2 ? b.id.z : b.id.w) = t.id;
}

namespace {

// fill(begin, end) over [0, n) in `threads` contiguous ranges, one per thread (the calling
// thread takes the first); the ranges depend only on n and the thread count.
template <class F>
void parallel_ranges(size_t n, int threads, const F& fill) {
  const int nt = std::max(1, threads);
  ThreadGroup pool;
  for (int k = 1; k < nt; ++k) pool.run([&fill, n, k, nt] { fill(n * k / nt, n * (k + 1) / nt); });
  fill(0, n / nt);
  pool.join();
}

// BVH2: the device triangles in reference order (the leaf order), filled by `threads` threads
// over contiguous blocks.
void emit_triangles(const Refs& refs, const std::vector<glm::vec3>& pos,
                    const std::vector<glm::uvec3>& tri, int threads, std::vector<BvhTri>& tris) {
  tris.resize(refs.size());
  auto fill = [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      const uint32_t id = refs[i].id();
      tris[i] = make_bvh_tri(pos, tri[id], id);
    }
  };
  parallel_ranges(refs.size(), refs.size() >= kParallelMin ? threads : 1, fill);
}

// Wide8: the leaf lanes' triangles written straight into the SoA blocks of four
// (kernels/geom/bvh_wide.h), in node order, so that the leaves of a node are adjacent. A leaf
// starts at the next free slot unless it would then touch more blocks than ceil(count / 4) (a
// leaf of 2 at lane 3 would span two), in which case it starts at the next block: every leaf
// costs the fewest block tests, and padding appears only where it saves one. Padding lanes copy
// the triangle of the slot before them, in the same block (so the four-wide test never
// computes on garbage; they are outside every leaf's slot range and masked). Lanes come in
// pointing at reference ranges (leaves are contiguous in reference order) and are re-pointed at
// their first slot. The placement is one sequential pass over the nodes (arithmetic only); the
// triangles and the padding are made on `threads` threads over node ranges, so the result does
// not depend on the thread count.
uint32_t leaf_slot(uint32_t p, uint32_t count) {
  return (p % 4 + count + 3) / 4 > (count + 3) / 4 ? (p + 3) & ~3u : p;
}

void make_leaf_blocks(BvhData& out, const Refs& refs, const std::vector<glm::vec3>& pos,
                      const std::vector<glm::uvec3>& tri, int threads) {
  auto leaf = [](uint32_t lane) { return lane != BVH_INVALID && bvh8_lane_count(lane) > 0; };
  const size_t nn = out.nodes8.size();
  // Per node: its first slot, and the reference of the slot before it (the triangle that pads
  // a gap at the node's start).
  std::vector<uint32_t> node_slot(nn + 1, 0), node_prev(nn + 1, 0);
  uint32_t p = 0, last = 0;
  for (size_t i = 0; i < nn; ++i) {
    node_slot[i] = p;
    node_prev[i] = last;
    for (uint32_t lane : out.nodes8[i].lane) {
      if (!leaf(lane)) continue;
      const uint32_t count = bvh8_lane_count(lane);
      last = bvh8_lane_index(lane) + count - 1;
      p = leaf_slot(p, count) + count;
    }
  }
  node_slot[nn] = p;
  if (size_t(p) > size_t(BVH8_MAX_INDEX))
    throw InputError("build_bvh: too many triangle slots for Wide8 (" + std::to_string(p) + ")");
  out.tris4.resize((size_t(p) + 3) / 4);
  // The triangles are gathered from the mesh in leaf order: the indices and positions of the
  // references 8 and 16 ahead are prefetched, the two steps of the dependent gather.
  const uint32_t nref = uint32_t(refs.size());
  auto put = [&](uint32_t slot, uint32_t ref) {
    if (ref + 16 < nref) __builtin_prefetch(&tri[refs[ref + 16].id()]);
    if (ref + 8 < nref) {
      const glm::uvec3& ahead = tri[refs[ref + 8].id()];
      __builtin_prefetch(&pos[ahead.x]);
      __builtin_prefetch(&pos[ahead.y]);
      __builtin_prefetch(&pos[ahead.z]);
    }
    const uint32_t id = refs[ref].id();
    bvh_tri4_set(out.tris4[slot / 4], int(slot % 4), make_bvh_tri(pos, tri[id], id));
  };
  // Two threads may write different lanes of the block shared at their range boundary: distinct
  // float / uint members (the host float4 is a struct of scalars, compat/cpp.h), so no data race.
  auto fill = [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      uint32_t q = node_slot[i], prev = node_prev[i];
      for (uint32_t& lane : out.nodes8[i].lane) {
        if (!leaf(lane)) continue;
        const uint32_t count = bvh8_lane_count(lane), start = bvh8_lane_index(lane);
        const uint32_t s = leaf_slot(q, count);
        for (; q < s; ++q) put(q, prev);  // padding
        for (uint32_t t = 0; t < count; ++t) put(s + t, start + t);
        lane = bvh8_lane(s, count);
        q = s + count;
        prev = start + count - 1;
      }
      if (i + 1 == nn)
        for (; q % 4 != 0; ++q) put(q, prev);  // the last block's padding
    }
  };
  parallel_ranges(nn, refs.size() >= kParallelMin ? threads : 1, fill);
}

struct Flattener {
  const Refs& refs;
  const BNode* pool;
  const std::vector<glm::vec3>& pos;
  const std::vector<glm::uvec3>& tri;
  BvhData& out;
  double inv_root_area;
  uint32_t merge_leaf = 0;  // Wide8: inner subtrees of at most this many triangles ...
  float merge_ratio = 0;    // ... and a leaf cost of at most merge_ratio x their SAH cost become leaves

  // Counts a leaf over refs[n.start, n.start + n.size) and returns its first reference, which
  // is its first index in out.tris (BVH2: the triangles are stored in reference order by
  // emit_triangles; Wide8: re-pointed at its block slots by make_leaf_blocks).
  uint32_t emit_leaf(const BNode& n) {
    out.leaves++;
    out.sah_cost += double(n.size) * double(n.area) * inv_root_area;
    return n.start;
  }

  void set_child(BvhNode2& dst, int side, const Box& b, uint32_t index, uint32_t count) {
    float4& mn = side == 0 ? dst.lmin : dst.rmin;
    float4& mx = side == 0 ? dst.lmax : dst.rmax;
    mn = f4(b.lo, index);
    mx = f4(b.hi, count);
  }

  // Wide8: collapses the binary tree below inner node n into one 8-wide node (Wald et al. 2008,
  // "Getting Rid of Packets": repeatedly open the child with the largest surface area), emits it
  // at out.nodes8[slot] and recurses depth first. level = depth of n in the wide tree.
  bool mergeable(const BNode* k) const {
    return k->size <= merge_leaf && float(k->size) <= merge_ratio * k->cost;
  }

  // The children of the wide node made from binary inner node n; returns their number.
  int collapse8(const BNode& n, const BNode* kids[8]) const {
    kids[0] = &pool[n.kid[0]];
    kids[1] = &pool[n.kid[1]];
    int nk = 2;
    // Open the largest-area child that must stay inner (more than merge_leaf triangles) first;
    // once none is left, spend the remaining lanes on the small inner children (largest first),
    // which costs no extra node. Inner children of at most merge_leaf triangles that are not
    // opened become one leaf lane over their contiguous triangle range.
    auto inner = [](const BNode* k) { return k->count == 0; };
    while (nk < 8) {
      int pick = -1;
      bool pick_big = false;
      float best = -1.f;
      for (int k = 0; k < nk; ++k) {
        if (!inner(kids[k])) continue;
        bool big = !mergeable(kids[k]);
        float a = kids[k]->area;
        if ((big && !pick_big) || (big == pick_big && a > best)) {
          best = a;
          pick = k;
          pick_big = big;
        }
      }
      if (pick < 0) break;
      const BNode* open = kids[pick];
      kids[pick] = &pool[open->kid[0]];
      kids[nk++] = &pool[open->kid[1]];
    }
    return nk;
  }

  void flatten8(const BNode& n, uint32_t slot, uint32_t level) {
    out.depth = std::max(out.depth, level + 1);
    out.sah_cost += double(n.area) * inv_root_area;
    const BNode* kids[8];
    const int nk = collapse8(n, kids);
    for (int k = 0; k < 8; ++k) set_lane(slot, k, Box(), BVH_INVALID, 0);
    for (int k = 0; k < nk; ++k) {
      const BNode& c = *kids[k];
      if (leaf8(c)) {
        uint32_t first = emit_leaf(c);
        set_lane(slot, k, c.box(), first, c.size);
      } else {
        uint32_t cs = uint32_t(out.nodes8.size());
        out.nodes8.emplace_back();
        set_lane(slot, k, c.box(), cs, 0);
        flatten8(c, cs, level + 1);
      }
    }
  }

  bool leaf8(const BNode& c) const { return c.count > 0 || mergeable(&c); }

  // flatten8 of the root on `threads` threads: the root's inner lanes are flattened into
  // separate node arrays (each with its own sums, one per lane, whatever the thread count, so
  // that the result does not depend on it), then appended in lane order with their inner lane
  // indices shifted. The collapse is bound by cache misses on the binary nodes, so the second
  // thread hides half of them.
  void flatten8_root(const BNode& root, int threads) {
    out.depth = std::max(out.depth, 2u);
    out.sah_cost += double(root.area) * inv_root_area;
    const BNode* kids[8];
    const int nk = collapse8(root, kids);
    for (int k = 0; k < 8; ++k) set_lane(0, k, Box(), BVH_INVALID, 0);
    std::vector<BvhData> sub(static_cast<size_t>(nk));
    std::vector<int> jobs;
    for (int k = 0; k < nk; ++k) {
      if (leaf8(*kids[k])) {
        set_lane(0, k, kids[k]->box(), emit_leaf(*kids[k]), kids[k]->size);
      } else {
        jobs.push_back(k);
      }
    }
    // Largest subtrees first, taken by the threads in turn.
    std::sort(jobs.begin(), jobs.end(), [&](int a, int b) { return kids[a]->size > kids[b]->size; });
    std::atomic<size_t> next{0};
    auto worker = [&] {
      for (size_t j; (j = next.fetch_add(1)) < jobs.size();) {
        const int k = jobs[j];
        Flattener f{refs, pool, pos, tri, sub[size_t(k)], inv_root_area, merge_leaf, merge_ratio};
        sub[size_t(k)].nodes8.emplace_back();
        f.flatten8(*kids[k], 0, 2);
      }
    };
    {
      ThreadGroup helpers;
      for (int t = 1; t < std::min(threads, int(jobs.size())); ++t) helpers.run(worker);
      worker();
      helpers.join();
    }
    for (int k = 0; k < nk; ++k) {
      if (leaf8(*kids[k])) continue;
      BvhData& d = sub[size_t(k)];
      const uint32_t offset = uint32_t(out.nodes8.size());
      for (BvhNode8& n : d.nodes8)
        for (uint32_t& lane : n.lane)
          if (lane != BVH_INVALID && bvh8_lane_count(lane) == 0) lane = bvh8_lane(bvh8_lane_index(lane) + offset, 0);
      out.nodes8.insert(out.nodes8.end(), d.nodes8.begin(), d.nodes8.end());
      set_lane(0, k, kids[k]->box(), offset, 0);
      out.sah_cost += d.sah_cost;
      out.leaves += d.leaves;
      out.depth = std::max(out.depth, d.depth);
    }
  }

  void set_lane(uint32_t slot, int k, const Box& b, uint32_t index, uint32_t count) {
    BvhNode8& d = out.nodes8[slot];  // by index: the vector grows during recursion
    d.lox.s[k] = b.lo.x; d.loy.s[k] = b.lo.y; d.loz.s[k] = b.lo.z;
    d.hix.s[k] = b.hi.x; d.hiy.s[k] = b.hi.y; d.hiz.s[k] = b.hi.z;
    d.lane[k] = index == BVH_INVALID ? BVH_INVALID : bvh8_lane(index, count);
  }

  // Flattens inner node n at out.nodes[slot] (depth first, left child next). level = depth of n.
  void flatten(const BNode& n, uint32_t slot, uint32_t level) {
    out.depth = std::max(out.depth, level + 1);  // its leaf children are one level deeper
    out.sah_cost += double(n.area) * inv_root_area;
    for (int side = 0; side < 2; ++side) {
      const BNode& k = pool[n.kid[side]];
      if (k.count > 0) {
        uint32_t first = emit_leaf(k);
        set_child(out.nodes[slot], side, k.box(), first, k.count);
      } else {
        uint32_t ks = uint32_t(out.nodes.size());
        out.nodes.emplace_back();
        set_child(out.nodes[slot], side, k.box(), ks, 0);
        flatten(k, ks, level + 1);
      }
    }
  }
};

// The references of at least kBigRefArea of the root box's half area (Builder::big), in
// reference order: two halves scanned on two threads. Empty when there are more than
// kBigRefsMax, as many as a sample represents.
std::vector<Ref> big_refs(const Refs& refs, const VBox& root_box, int threads) {
  const float min_area = kBigRefArea * root_box.half_area();
  const int parts = threads > 1 ? 2 : 1;
  std::vector<Ref> found[2];
  auto scan = [&](int part) {
    const size_t begin = refs.size() * size_t(part) / size_t(parts), end = refs.size() * size_t(part + 1) / size_t(parts);
    for (size_t i = begin; i < end; ++i) {
      VBox rb;
      rb.grow(refs[i].lo, refs[i].hi());
      if (rb.half_area() < min_area) continue;
      if (found[part].size() == kBigRefsMax) {  // too many: stop, and none are kept
        found[part].resize(kBigRefsMax + 1);
        return;
      }
      found[part].push_back(refs[i]);
    }
  };
  {
    ThreadGroup helpers;
    if (parts == 2) helpers.run([&] { scan(1); });
    scan(0);
    helpers.join();
  }
  if (found[0].size() + found[1].size() > kBigRefsMax) return {};
  found[0].insert(found[0].end(), found[1].begin(), found[1].end());
  return found[0];
}

}  // namespace

BvhData build_bvh(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
                  const BvhBuildOptions& opts) {
  const auto t0 = std::chrono::steady_clock::now();
  auto since_start = [t0] { return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(); };
  if (opts.layout != BvhLayout::Bvh2 && opts.layout != BvhLayout::Wide8)
    throw std::invalid_argument("build_bvh: unknown BvhLayout");
  if (opts.max_leaf < 1 || opts.max_leaf > int(BVH8_MAX_LEAF))
    throw std::invalid_argument("build_bvh: max_leaf must be in 1..15");
  if (opts.merge_leaf < 0 || opts.merge_leaf > int(BVH8_MAX_LEAF))
    throw std::invalid_argument("build_bvh: merge_leaf must be in 0..15");
  if (!(opts.merge_ratio >= 0.0)) throw std::invalid_argument("build_bvh: merge_ratio must be >= 0");
  if (opts.bins < 4 || opts.bins > 64) throw std::invalid_argument("build_bvh: bins must be in 4..64");
  if (opts.bin_sample != 0 && (opts.bin_sample < 16 || opts.bin_sample > (1 << 24)))
    throw std::invalid_argument("build_bvh: bin_sample must be 0 or in 16..2^24");
  if (opts.sah_block != 0 && opts.sah_block != 1 && opts.sah_block != 2 && opts.sah_block != 4 && opts.sah_block != 8)
    throw std::invalid_argument("build_bvh: sah_block must be 0, 1, 2, 4 or 8");
  const int sah_block = opts.sah_block != 0 ? opts.sah_block
                                            : (opts.layout == BvhLayout::Wide8 && triangles.size() >= kBlockSahMin ? 4 : 1);
  // Wide8 lanes hold 28-bit indices; the binary node pool (about 2N nodes) uses 32-bit ones.
  if (triangles.size() > size_t(opts.layout == BvhLayout::Wide8 ? BVH8_MAX_INDEX : (1u << 30)))
    throw InputError("build_bvh: too many triangles (" + std::to_string(triangles.size()) + ")");

  for (size_t v = 0; v < positions.size(); ++v) {
    const glm::vec3& p = positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw InputError("build_bvh: positions[" + std::to_string(v) + "] is not finite");
    // The builder adds and subtracts coordinates (centroids, extents): keep those finite.
    if (std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)}) > kMaxCoordinate)
      throw InputError("build_bvh: positions[" + std::to_string(v) + "] has a coordinate of magnitude > 1e37");
  }
  Refs refs(triangles.size());
  VBox root_box, root_cbox;
  for (size_t i = 0; i < triangles.size(); ++i) {
    const glm::uvec3& t = triangles[i];
    for (int k = 0; k < 3; ++k)
      if (t[k] >= positions.size())
        throw InputError("build_bvh: triangles[" + std::to_string(i) + "] vertex " +
                         std::to_string(k) + " index " + std::to_string(t[k]) + " >= " +
                         std::to_string(positions.size()) + " positions");
    Ref& r = refs[i];
    const glm::vec3 &p0 = positions[t.x], &p1 = positions[t.y], &p2 = positions[t.z];
    float idf;
    const uint32_t id = uint32_t(i);
    std::memcpy(&idf, &id, 4);
    r.lo = v4{std::min({p0.x, p1.x, p2.x}), std::min({p0.y, p1.y, p2.y}), std::min({p0.z, p1.z, p2.z}), 0.f};
    r.hi_id = v4{std::max({p0.x, p1.x, p2.x}), std::max({p0.y, p1.y, p2.y}), std::max({p0.z, p1.z, p2.z}), idf};
    root_box.grow(r.lo, r.hi());
    const v4 c = r.c2();
    root_cbox.grow(c, c);
  }

  BvhData out;
  out.layout = opts.layout;
  out.sah_block = uint32_t(sah_block);
  out.triangles = uint32_t(triangles.size());
  Box empty_box;  // (+inf, -inf): rejected by every slab test

  if (refs.empty()) {
    Flattener f{refs, nullptr, positions, triangles, out, 0.0};
    if (opts.layout == BvhLayout::Wide8) {
      out.nodes8.emplace_back();
      for (int k = 0; k < 8; ++k) f.set_lane(0, k, empty_box, BVH_INVALID, 0);
    } else {
      out.nodes.emplace_back();
      f.set_child(out.nodes[0], 0, empty_box, BVH_INVALID, 0);
      f.set_child(out.nodes[0], 1, empty_box, BVH_INVALID, 0);
    }
    out.depth = 1;
  } else {
    const int max_threads = opts.threads > 0 ? opts.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    // Small meshes use one thread where the pool's jobs cost more than they save (Spot, 5.9k
    // triangles: 1.17 -> 0.84 ms with the tree on two threads; flattening did not gain).
    const int tree_threads = refs.size() >= kParallelTreeMin ? max_threads : 1;
    const int threads = refs.size() >= kParallelMeshMin ? max_threads : 1;
    Builder b(refs, opts.max_leaf, uint32_t(__builtin_ctz(unsigned(sah_block))), opts.bins, tree_threads);
    b.bin_sample = uint32_t(opts.bin_sample);
    if (b.bin_sample > 0 && refs.size() >= 16 * size_t(b.bin_sample)) b.big = big_refs(refs, root_box, threads);
    out.phases.refs_ms = since_start();
    const BNode* root = &b.pool[b.run(root_box, root_cbox)];
    out.phases.tree_ms = since_start() - out.phases.refs_ms;
    float ra = root->area;
    double inv = ra > 0.f ? 1.0 / double(ra) : 0.0;
    out.binary_sah = double(root->sah) + (root->count > 0 ? 1.0 : 0.0);  // a root leaf's node, as sah_cost counts it
    out.bounds_min = root->box().lo;
    out.bounds_max = root->box().hi;
    // BVH2: the triangles are written by another thread while the nodes are flattened (both
    // only read the references and the pool). Wide8 writes them into its blocks afterwards.
    ThreadGroup emitter;
    if (opts.layout == BvhLayout::Bvh2) {
      if (threads > 1)
        emitter.run([&] { emit_triangles(refs, positions, triangles, threads - 1, out.tris); });
      else
        emit_triangles(refs, positions, triangles, 1, out.tris);
    }
    Flattener f{refs, b.pool.data(), positions, triangles, out, inv, uint32_t(opts.layout == BvhLayout::Wide8 ? opts.merge_leaf : 0),
                 float(opts.merge_ratio)};
    if (opts.layout == BvhLayout::Wide8) {
      out.nodes8.emplace_back();
      if (root->count > 0) {
        out.sah_cost += 1.0;
        for (int k = 0; k < 8; ++k) f.set_lane(0, k, Box(), BVH_INVALID, 0);
        uint32_t first = f.emit_leaf(*root);
        f.set_lane(0, 0, root->box(), first, root->count);
        out.depth = 2;
      } else {
        f.flatten8_root(*root, threads);
      }
    } else {
      out.nodes.reserve(std::max<size_t>(1, (b.used.load() - 1) / 2));  // the inner binary nodes
      out.nodes.emplace_back();
      if (root->count > 0) {
        // A root leaf: one node whose left child is that leaf, right child absent. Its SAH cost
        // counts the traversal step of that node.
        out.sah_cost += 1.0;
        uint32_t first = f.emit_leaf(*root);
        f.set_child(out.nodes[0], 0, root->box(), first, root->count);
        f.set_child(out.nodes[0], 1, empty_box, BVH_INVALID, 0);
        out.depth = 2;
      } else {
        f.flatten(*root, 0, 1);
      }
    }
    const double flattened = since_start();
    out.phases.flatten_ms = flattened - out.phases.refs_ms - out.phases.tree_ms;
    emitter.join();
    if (opts.layout == BvhLayout::Wide8) make_leaf_blocks(out, refs, positions, triangles, threads);
    out.phases.triangles_ms = since_start() - flattened;
  }
  out.nodes.shrink_to_fit();
  out.nodes8.shrink_to_fit();
  out.build_ms = since_start();
  return out;
}

}  // namespace spmmrt
