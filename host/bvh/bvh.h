// Host BVH builder: binned SAH over triangles, flattened into the device layouts of
// kernels/geom/bvh.h (the structs are defined there once and only checked here).
#pragma once

#include <glm/glm.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "geom/bvh.h"

namespace spmmrt {

// Which device layout to build. Chosen per device by the caller (ARCHITECTURE.md: device choices
// are data): Bvh2 is the GPU-style two-box node (BvhNode2, bvh_closest / bvh_occluded);
// Wide8 the CPU layout with eight SoA child boxes tested as float8 (BvhNode8, bvh8_closest /
// bvh8_occluded), collapsed from the same binary SAH tree.
enum class BvhLayout { Bvh2 = 0, Wide8 = 1 };

struct BvhBuildOptions {
  BvhLayout layout = BvhLayout::Bvh2;
  int max_leaf = 4;   // largest leaf of the binary tree (1..15); smaller leaves may still win by SAH
  int bins = 16;      // SAH bins per axis (4..64)
  // Wide8 only: a binary subtree of at most merge_leaf triangles that the collapse does not open
  // becomes one leaf lane (0..15; 0 = leaves only where the binary build made them).
  int merge_leaf = 12;
  // ... provided its leaf cost (triangle count) is at most merge_ratio x the subtree's SAH cost
  // (C_trav = C_isect = 1): large non-overlapping triangles stay split.
  double merge_ratio = 2.0;
  // The SAH's intersection cost is paid per block of sah_block triangles (0, 1, 2, 4 or 8;
  // 0 = the layout's: Wide8 4, its leaf blocks tested four at a time, as Embree's sahBlockSize,
  // but 1 for meshes under 1024 triangles; BVH2 1). With blocks of 4 and max_leaf 4 every binary
  // node of at most 4 triangles is a leaf.
  int sah_block = 0;
  // Nodes of at least 16 x bin_sample triangles choose their split from every
  // (count / bin_sample)-th triangle (0 = bin all), plus the mesh's few large triangles (at
  // least 1/4096 of the root box's half area, at most 4096 of them), which a sample would miss:
  // about 10% of the build time of a 1M-triangle mesh, with trees within 0.5% of Embree's SAH
  // on the benchmark scenes (docs/PERFORMANCE.md).
  // Smaller nodes always bin all.
  int bin_sample = 4096;
  // 0 = std::thread::hardware_concurrency(). Meshes under 4096 triangles use one thread, under
  // 32k one thread for everything but the binary tree.
  int threads = 0;
};

// Arrays of at least kLargeArrayBytes come from 2 MiB-aligned memory advised to transparent huge
// pages (madvise MADV_HUGEPAGE where the kernel has it, as Embree does for its BVH memory): the
// first touch of a fresh array then takes one page fault per 2 MiB instead of per 4 KiB. The
// node pool and the leaf blocks of a 1M-triangle mesh (117 and 44 MB) are such arrays, written
// once each (docs/PERFORMANCE.md, "BVH build").
// Smaller arrays use operator new: glibc serves those from its heap, whose pages a later build
// reuses without faults (glibc maps arrays above 32 MiB afresh every time), and a bunny-sized
// build with its 3.5 MB of leaf blocks on huge pages took 2.5x as long to write them. Throws
// std::bad_alloc as operator new does.
constexpr size_t kHugePageBytes = size_t(2) << 20;
constexpr size_t kLargeArrayBytes = size_t(32) << 20;
void* large_allocate(size_t bytes);
void large_deallocate(void* p, size_t bytes) noexcept;

// std::allocator, except that resize() default-initialises (elements of a trivial type are left
// unwritten instead of zeroed) and large arrays get huge pages (large_allocate). The builder
// writes every leaf block on several threads, which then also take the page faults; zeroing the
// 48 MB of a 1M-triangle mesh first took 18-20 ms on one thread.
template <class T>
struct UninitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}
  T* allocate(size_t n) {
    if (n > size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    return n * sizeof(T) >= kLargeArrayBytes ? static_cast<T*>(large_allocate(n * sizeof(T))) : std::allocator<T>::allocate(n);
  }
  void deallocate(T* p, size_t n) noexcept {
    if (n * sizeof(T) >= kLargeArrayBytes)
      large_deallocate(p, n * sizeof(T));
    else
      std::allocator<T>::deallocate(p, n);
  }
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible<U>::value) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};
using BvhBlocks = std::vector<BvhTri4, UninitAllocator<BvhTri4>>;

struct BvhData {
  BvhLayout layout = BvhLayout::Bvh2;
  std::vector<BvhNode2> nodes;   // Bvh2: nodes[0] is the root; never empty for Bvh2
  std::vector<BvhNode8> nodes8;  // Wide8: nodes8[0] is the root; never empty for Wide8
  std::vector<BvhTri> tris;     // Bvh2: leaf order, id = original triangle id (empty for Wide8)
  BvhBlocks tris4;              // Wide8: leaf blocks of four (empty for Bvh2)
  double build_ms = 0;          // wall time of build_bvh
  // Its phases (wall ms): references and root boxes, the binary SAH tree, flattening into the
  // device nodes (BVH2: overlapped with writing the triangles from 32k triangles, which are
  // written within it on one thread below that), the triangles after the nodes
  // (Wide8: the leaf blocks; BVH2: waiting for the triangle writer).
  struct Phases {
    double refs_ms = 0, tree_ms = 0, flatten_ms = 0, triangles_ms = 0;
  } phases;
  // SAH cost with C_trav = 1, C_isect = 1, normalised by the root box area:
  //   sum_inner A(n)/A(root) + sum_leaves count(l) A(l)/A(root)   (MacDonald & Booth 1990)
  // where "inner" are the device nodes (BvhNode2 or BvhNode8: one traversal step each).
  double sah_cost = 0;
  // SAH cost of the binary tree the layout was made from, in the build's own units (C_trav = 1,
  // C_isect = 1 per block of sah_block triangles, normalised by the root box area). BVH2 with
  // sah_block 1: the same tree as sah_cost measures.
  double binary_sah = 0;
  uint32_t sah_block = 1;
  uint32_t depth = 0;       // longest root-to-leaf path in nodes (root leaf level = 1)
  uint32_t leaves = 0;
  uint32_t triangles = 0;   // input triangle count
  glm::vec3 bounds_min{0}, bounds_max{0};
  size_t bytes() const {
    return nodes.size() * sizeof(BvhNode2) + nodes8.size() * sizeof(BvhNode8) +
           tris.size() * sizeof(BvhTri) + tris4.size() * sizeof(BvhTri4);
  }
  double bytes_per_triangle() const { return triangles ? double(bytes()) / triangles : 0.0; }
  // The triangle array of the layout (tris or tris4), as the device reads it.
  const void* device_tris() const {
    return layout == BvhLayout::Wide8 ? static_cast<const void*>(tris4.data()) : static_cast<const void*>(tris.data());
  }
  size_t device_tris_bytes() const { return tris.size() * sizeof(BvhTri) + tris4.size() * sizeof(BvhTri4); }
};

// Builds the BVH. Triangles index into positions; degenerate and zero-area triangles are kept
// (they never hit). Throws spmmrt::InputError on a vertex index out of range, a non-finite
// position or one beyond 1e37 in magnitude (naming the triangle / vertex), or too many
// triangles (2^28 - 1 for Wide8, 2^30 for BVH2); std::invalid_argument on bad options. The
// result does not depend on opts.threads; an exception in a builder thread is rethrown here.
BvhData build_bvh(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
                  const BvhBuildOptions& opts = {});

// The device triangle of triangle `id` (vertices tri of positions). A triangle of exactly zero
// area collapses to its first vertex: the watertight test then sees U = V = W = 0 and det = 0
// for every ray, whereas the rounded shear of three collinear points could otherwise leave a
// sliver that a grazing ray hits. No surface is lost. Used by the builder and the refit.
BvhTri make_bvh_tri(const std::vector<glm::vec3>& positions, const glm::uvec3& tri, uint32_t id);

// Writes t into lane j (0..3) of a Wide8 leaf block (the kernels read it with bvh_tri4_vertex).
void bvh_tri4_set(BvhTri4& b, int j, const BvhTri& t);

// Vertex k (0..2) of a device triangle.
inline glm::vec3 bvh_tri_pos(const BvhTri& t, int k) {
  const V3 v = bvh_tri_vertex(&t, k);  // the kernels' accessor (exact in a float or double build)
  return {float(v.x), float(v.y), float(v.z)};
}

// Traversal: call bvh_closest / bvh_occluded (Bvh2: data.nodes.data(), data.tris.data()) or
// bvh8_closest / bvh8_occluded (Wide8: data.nodes8.data(), data.tris4.data()) of
// kernels/geom/bvh.h directly (host reference build of the device code).

}  // namespace spmmrt
