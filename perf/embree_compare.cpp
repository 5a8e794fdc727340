// spmmrt BVH2 traversal on the OpenCL device (PoCL) versus Embree 3 on the same triangles and
// the same rays: primary (pinhole, framing the bounds), shadow (to a point above the scene) and
// AO (cosine hemisphere, radius r) rays from the primary hits. Validates hit agreement before
// printing Mrays/s per ray kind, spmmrt/Embree ratios, build times and SAH costs as JSON.
#include <embree3/rtcore.h>

#include <CL/opencl.hpp>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <thread>

#include "bench/scenes.h"
#include "bvh/bvh.h"
#include "bvh/bvh_stats.h"
#include "cl/device.h"
#include "perf_util.h"
#include "scene/scene.h"

using namespace spmmrt;
using json = nlohmann::json;

namespace {

// ---- Embree -------------------------------------------------------------------------------

struct EmbreeScene {
  RTCDevice dev = nullptr;
  RTCScene scene = nullptr;
  double build_ms = 0;
};

// Builds the scene on device dev (a new device with `threads` threads when dev is null).
EmbreeScene embree_build(const perf::TriMesh& m, int threads, RTCDevice dev = nullptr) {
  EmbreeScene e;
  std::string cfg = "threads=" + std::to_string(threads);
  e.dev = dev ? dev : rtcNewDevice(cfg.c_str());
  if (!e.dev) throw std::runtime_error("rtcNewDevice failed");
  double t0 = perf::now_ms();
  e.scene = rtcNewScene(e.dev);
  rtcSetSceneBuildQuality(e.scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry g = rtcNewGeometry(e.dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_MEDIUM);
  float* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 12, m.pos.size()));
  std::memcpy(vb, m.pos.data(), m.pos.size() * 12);
  unsigned* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0,
                                                                RTC_FORMAT_UINT3, 12, m.tri.size()));
  std::memcpy(ib, m.tri.data(), m.tri.size() * 12);
  rtcCommitGeometry(g);
  rtcAttachGeometry(e.scene, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(e.scene);
  e.build_ms = perf::now_ms() - t0;
  return e;
}

// SAH cost of Embree's generic builder (rtcBuildBVH, MEDIUM, binary, leaves <= max_leaf,
// C_trav = 1, C_isect = 1 per block of sah_block triangles, the builder's sahBlockSize) measured
// with the same formula as spmmrt's BvhData::binary_sah (sah_block 1: BvhData::sah_cost of BVH2).
struct EmbNode {
  bool leaf = false;
  unsigned count = 0;
  EmbNode* kid[2] = {nullptr, nullptr};
  float kid_area[2] = {0, 0};  // setNodeBounds may come before setNodeChildren
};
float box_area(const RTCBounds* b) {
  float ex = b->upper_x - b->lower_x, ey = b->upper_y - b->lower_y, ez = b->upper_z - b->lower_z;
  return 2.f * (ex * ey + ey * ez + ez * ex);
}
void* emb_create_node(RTCThreadLocalAllocator a, unsigned, void*) {
  return new (rtcThreadLocalAlloc(a, sizeof(EmbNode), 16)) EmbNode();
}
void emb_set_children(void* n, void** c, unsigned cnt, void*) {
  for (unsigned i = 0; i < cnt && i < 2; ++i) static_cast<EmbNode*>(n)->kid[i] = static_cast<EmbNode*>(c[i]);
}
void emb_set_bounds(void* n, const RTCBounds** b, unsigned cnt, void*) {
  for (unsigned i = 0; i < cnt && i < 2; ++i) static_cast<EmbNode*>(n)->kid_area[i] = box_area(b[i]);
}
void* emb_create_leaf(RTCThreadLocalAllocator a, const RTCBuildPrimitive*, size_t n, void*) {
  EmbNode* l = new (rtcThreadLocalAlloc(a, sizeof(EmbNode), 16)) EmbNode();
  l->leaf = true;
  l->count = unsigned(n);
  return l;
}
double emb_sah(const EmbNode* n, double area, double inv_root, unsigned block) {
  if (n->leaf) return double((n->count + block - 1) / block) * area * inv_root;
  double s = area * inv_root;
  for (int i = 0; i < 2; ++i)
    if (n->kid[i]) s += emb_sah(n->kid[i], n->kid_area[i], inv_root, block);
  return s;
}

struct EmbreeSah {
  double build_ms = 0, sah = 0;
};
EmbreeSah embree_builder_sah(RTCDevice dev, const perf::TriMesh& m, int max_leaf, unsigned block) {
  std::vector<RTCBuildPrimitive> prims(m.tri.size());
  RTCBounds root{INFINITY, INFINITY, INFINITY, 0, -INFINITY, -INFINITY, -INFINITY, 0};
  for (size_t i = 0; i < m.tri.size(); ++i) {
    glm::vec3 lo = glm::min(glm::min(m.pos[m.tri[i].x], m.pos[m.tri[i].y]), m.pos[m.tri[i].z]);
    glm::vec3 hi = glm::max(glm::max(m.pos[m.tri[i].x], m.pos[m.tri[i].y]), m.pos[m.tri[i].z]);
    prims[i] = {lo.x, lo.y, lo.z, 0u, hi.x, hi.y, hi.z, unsigned(i)};
    root.lower_x = std::min(root.lower_x, lo.x); root.lower_y = std::min(root.lower_y, lo.y);
    root.lower_z = std::min(root.lower_z, lo.z); root.upper_x = std::max(root.upper_x, hi.x);
    root.upper_y = std::max(root.upper_y, hi.y); root.upper_z = std::max(root.upper_z, hi.z);
  }
  RTCBVH bvh = rtcNewBVH(dev);
  RTCBuildArguments args = rtcDefaultBuildArguments();
  args.buildQuality = RTC_BUILD_QUALITY_MEDIUM;
  args.maxBranchingFactor = 2;
  args.maxLeafSize = unsigned(max_leaf);
  args.sahBlockSize = block;
  args.maxDepth = 64;
  args.traversalCost = 1.f;
  args.intersectionCost = 1.f;
  args.bvh = bvh;
  args.primitives = prims.data();
  args.primitiveCount = prims.size();
  args.primitiveArrayCapacity = prims.size();
  args.createNode = emb_create_node;
  args.setNodeChildren = emb_set_children;
  args.setNodeBounds = emb_set_bounds;
  args.createLeaf = emb_create_leaf;
  double t0 = perf::now_ms();
  EmbNode* r = static_cast<EmbNode*>(rtcBuildBVH(&args));
  EmbreeSah out;
  out.build_ms = perf::now_ms() - t0;
  double ra = box_area(&root);
  out.sah = emb_sah(r, ra, 1.0 / ra, block);
  if (r->leaf) out.sah += 1.0;  // as spmmrt counts a root leaf's node
  rtcReleaseBVH(bvh);
  return out;
}

// Runs f(i) for i in [0, n) on `threads` std::threads (interleaved blocks of 64).
template <class F>
double parallel_ms(size_t n, int threads, F f) {
  std::atomic<size_t> next{0};
  double t0 = perf::now_ms();
  std::vector<std::thread> ts;
  for (int t = 0; t < threads; ++t)
    ts.emplace_back([&] {
      for (;;) {
        size_t b = next.fetch_add(64);
        if (b >= n) break;
        for (size_t i = b; i < std::min(n, b + 64); ++i) f(i);
      }
    });
  for (auto& t : ts) t.join();
  return perf::now_ms() - t0;
}

struct Hits {
  std::vector<float> t;
  std::vector<uint32_t> prim;  // HIT_NONE = miss
  std::vector<uint8_t> occ;
};

double embree_trace(const EmbreeScene& e, const std::vector<float4>& rays, bool occlusion,
                    int threads, Hits* h) {
  size_t n = rays.size() / 2;
  if (occlusion) h->occ.assign(n, 0); else { h->t.assign(n, 0); h->prim.assign(n, HIT_NONE); }
  return parallel_ms(n, threads, [&](size_t i) {
    const float4& a = rays[2 * i];
    const float4& b = rays[2 * i + 1];
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (occlusion) {
      RTCRay r;
      r.org_x = a.x; r.org_y = a.y; r.org_z = a.z; r.tnear = a.w;
      r.dir_x = b.x; r.dir_y = b.y; r.dir_z = b.z; r.tfar = b.w;
      r.time = 0; r.mask = ~0u; r.id = 0; r.flags = 0;
      rtcOccluded1(e.scene, &ctx, &r);
      h->occ[i] = r.tfar < 0.f;  // -inf when occluded
    } else {
      RTCRayHit rh;
      RTCRay& r = rh.ray;
      r.org_x = a.x; r.org_y = a.y; r.org_z = a.z; r.tnear = a.w;
      r.dir_x = b.x; r.dir_y = b.y; r.dir_z = b.z; r.tfar = b.w;
      r.time = 0; r.mask = ~0u; r.id = 0; r.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(e.scene, &ctx, &rh);
      h->t[i] = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? INFINITY : r.tfar;
      h->prim[i] = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? HIT_NONE : rh.hit.primID;
    }
  });
}

// Host C++ build of the same traversal header (float), for reference.
double host_trace(const BvhData& b, const std::vector<float4>& rays, bool occlusion, int threads,
                  Hits* h) {
  size_t n = rays.size() / 2;
  if (occlusion) h->occ.assign(n, 0); else { h->t.assign(n, 0); h->prim.assign(n, HIT_NONE); }
  const bool wide = b.layout == BvhLayout::Wide8;
  return parallel_ms(n, threads, [&](size_t i) {
    const float4& a = rays[2 * i];
    const float4& d = rays[2 * i + 1];
    Ray r = ray_make(v3(a.x, a.y, a.z), v3(d.x, d.y, d.z), a.w, d.w);
    if (occlusion) {
      h->occ[i] = uint8_t((wide ? bvh8_occluded(b.nodes8.data(), b.tris4.data(), r)
                                : bvh_occluded(b.nodes.data(), b.tris.data(), r)) & 1);
    } else {
      Hit hh;
      if (wide)
        bvh8_closest(b.nodes8.data(), b.tris4.data(), r, &hh);
      else
        bvh_closest(b.nodes.data(), b.tris.data(), r, &hh);
      h->t[i] = hh.prim == HIT_NONE ? INFINITY : hh.t;
      h->prim[i] = hh.prim;
    }
  });
}

// ---- OpenCL -------------------------------------------------------------------------------

// The first device of the first platform that has one (the tracers' device).
cl::Device first_device() {
  std::vector<cl::Platform> plats;
  cl::Platform::get(&plats);
  for (auto& p : plats) {
    std::vector<cl::Device> devs;
    try { p.getDevices(CL_DEVICE_TYPE_ALL, &devs); } catch (const cl::Error&) { continue; }
    if (!devs.empty()) return devs[0];
  }
  throw std::runtime_error("no OpenCL device");
}

struct ClTracer {
  cl::Context ctx;
  cl::Device dev;
  cl::CommandQueue q;
  cl::Program prog;
  cl::Buffer nodes, tris;
  std::string device_name;
  double build_ms = 0;
  bool wide = false;
  // Launch shape: work-group size and rays per work-item (trace.cl's SPMM_RAYS_PER_ITEM), the
  // device policy's trace_local_size and trace_items_per_work_item unless set otherwise before init.
  size_t local = 64, per_item = 1;

  // A tracer of its own: context, program (trace.cl with extra_opts) and a copy of b. With
  // share set (a kernel variant of the same BVH), share's context and BVH buffers instead, so
  // that the two tracers read the same memory and differ only in their code (separate copies
  // were placed differently in memory and biased A/A runs of the sphere's diffuse rays by up to
  // 14%).
  void init(const BvhData& b, const std::string& extra_opts = "", const ClTracer* share = nullptr) {
    if (share) {
      dev = share->dev;
      device_name = share->device_name;
      ctx = share->ctx;
      q = share->q;
      nodes = share->nodes;
      tris = share->tris;
      wide = share->wide;
      build_program(extra_opts);
      return;
    }
    dev = first_device();
    device_name = dev.getInfo<CL_DEVICE_NAME>();
    ctx = cl::Context(dev);
    q = cl::CommandQueue(ctx, dev);
    build_program(extra_opts);
    wide = b.layout == BvhLayout::Wide8;
    nodes = wide ? cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                              b.nodes8.size() * sizeof(BvhNode8), const_cast<BvhNode8*>(b.nodes8.data()))
                 : cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                              b.nodes.size() * sizeof(BvhNode2), const_cast<BvhNode2*>(b.nodes.data()));
    tris = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, b.device_tris_bytes(),
                      const_cast<void*>(b.device_tris()));
  }

  void build_program(const std::string& extra_opts) {
    std::ifstream f(SPMMRT_SOURCE_DIR "/kernels/geom/trace.cl");
    std::stringstream ss;
    ss << f.rdbuf();
    prog = cl::Program(ctx, ss.str());
    std::string opts = "-cl-std=CL1.2 -I " SPMMRT_SOURCE_DIR "/kernels -DSPMM_RAYS_PER_ITEM=" +
                       std::to_string(per_item) + "u " + extra_opts;
    double t0 = perf::now_ms();
    try {
      prog.build({dev}, opts.c_str());
    } catch (const cl::Error&) {
      throw std::runtime_error("kernels/geom/trace.cl build failed:\n" +
                               prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(dev));
    }
    build_ms = perf::now_ms() - t0;
    std::string log = prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(dev);
    if (log.find_first_not_of(" \n\r\t") != std::string::npos) std::cerr << "kernels/geom/trace.cl build log:\n" << log << "\n";
  }

  // One traced batch: the kernel with its buffers, launched once untimed when prepared (PoCL
  // compiles per launch shape), then timed launch by launch so that all tracers of a run can
  // be interleaved rep by rep (the machines are shared: a slow phase then hits all of them).
  struct Job {
    cl::Kernel k;
    cl::Buffer rb, out, flags;
    size_t global = 0;
    cl_uint n = 0;
    bool occlusion = false;
    double best_ms = 1e30;
  };
  Job prepare(const std::vector<float4>& rays, bool occlusion) {
    Job j;
    j.n = cl_uint(rays.size() / 2);
    j.occlusion = occlusion;
    j.rb = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, rays.size() * sizeof(float4),
                      const_cast<float4*>(rays.data()));
    j.out = cl::Buffer(ctx, CL_MEM_WRITE_ONLY, size_t(j.n) * (occlusion ? 4 : 16));
    j.flags = cl::Buffer(ctx, CL_MEM_WRITE_ONLY, size_t(j.n) * 4);
    std::string kname = std::string(wide ? "trace8_" : "trace_") + (occlusion ? "occluded" : "closest");
    j.k = cl::Kernel(prog, kname.c_str());
    int a = 0;
    j.k.setArg(a++, nodes); j.k.setArg(a++, tris); j.k.setArg(a++, j.rb);
    if (!occlusion) j.k.setArg(a++, j.out);
    j.k.setArg(a++, occlusion ? j.out : j.flags); j.k.setArg(a++, j.n);
    j.global = clx::Context::items_global_size(j.n, per_item, local);
    q.enqueueNDRangeKernel(j.k, cl::NullRange, cl::NDRange(j.global), cl::NDRange(local));
    q.finish();
    return j;
  }
  void time_once(Job& j) {
    double t0 = perf::now_ms();
    q.enqueueNDRangeKernel(j.k, cl::NullRange, cl::NDRange(j.global), cl::NDRange(local));
    q.finish();
    j.best_ms = std::min(j.best_ms, perf::now_ms() - t0);
  }
  void read(Job& j, Hits* h) {
    const cl_uint n = j.n;
    if (j.occlusion) {
      std::vector<cl_uint> o(n);
      q.enqueueReadBuffer(j.out, CL_TRUE, 0, n * 4, o.data());
      h->occ.resize(n);
      for (cl_uint i = 0; i < n; ++i) h->occ[i] = uint8_t(o[i] & 1);
    } else {
      std::vector<float4> o(n);
      std::vector<cl_uint> fl(n);
      q.enqueueReadBuffer(j.out, CL_TRUE, 0, n * 16, o.data());
      q.enqueueReadBuffer(j.flags, CL_TRUE, 0, n * 4, fl.data());
      h->t.resize(n);
      h->prim.resize(n);
      for (cl_uint i = 0; i < n; ++i) {
        std::memcpy(&h->prim[i], &o[i].w, 4);
        if (fl[i] & BVH_STACK_OVERFLOW) h->prim[i] = HIT_NONE - 1u;  // reported as a mismatch
        h->t[i] = h->prim[i] == HIT_NONE ? INFINITY : o[i].x;
      }
    }
  }
};

// ---- Rays ---------------------------------------------------------------------------------

struct View {
  glm::vec3 lo, hi, c;
  float radius;
  // The square area light of the shadow rays (horizontal, side x side, centred at light):
  // by default above the scene's bounds; with --scene-light the scene's own emitters.
  glm::vec3 light;
  float side;
};

// The bounds of the emissive triangles of a scene, as a horizontal square light 0.1% of the
// scene's height below them (so that the shadow segments end in front of the lamp). False when
// the scene has no emitter.
bool scene_light(const Scene& s, View* f) {
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    const glm::vec3 e = s.materials.at(s.tri_material.at(t)).emission;
    if (!(e.x > 0.f || e.y > 0.f || e.z > 0.f)) continue;
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, s.positions[s.triangles[t][k]]);
      hi = glm::max(hi, s.positions[s.triangles[t][k]]);
    }
  }
  if (!(lo.x <= hi.x)) return false;
  f->light = glm::vec3(0.5f * (lo.x + hi.x), lo.y - 1e-3f * (f->hi.y - f->lo.y), 0.5f * (lo.z + hi.z));
  f->side = std::min(hi.x - lo.x, hi.z - lo.z);
  return true;
}

std::vector<float4> primary_rays(const View& f, int w, int h) {
  // Pinhole camera framing the bounding sphere from the front and slightly above (40 deg fov).
  const float fov = 40.f * 3.14159265f / 180.f;
  glm::vec3 dir = glm::normalize(glm::vec3(0.3f, -0.5f, -1.f));
  glm::vec3 eye = f.c - dir * (f.radius / std::sin(0.5f * fov) * 1.05f);
  glm::vec3 right = glm::normalize(glm::cross(dir, glm::vec3(0, 1, 0)));
  glm::vec3 up = glm::cross(right, dir);
  float th = std::tan(0.5f * fov);
  std::vector<float4> rays;
  rays.reserve(size_t(w) * h * 2);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float sx = (2.f * (x + 0.5f) / w - 1.f) * th, sy = (1.f - 2.f * (y + 0.5f) / h) * th;
      glm::vec3 d = glm::normalize(dir + sx * right + sy * up);
      rays.push_back(make_float4(eye.x, eye.y, eye.z, 0.f));
      rays.push_back(make_float4(d.x, d.y, d.z, INFINITY));
    }
  return rays;
}

// Shadow and AO rays from the reference (Embree) primary hits: origins offset with the
// kernels' offset_ray_origin along the geometric normal facing the incoming ray.
void secondary_rays(const perf::TriMesh& m, const View& f, const std::vector<float4>& prim_rays,
                    const Hits& ph, float ao_radius, std::vector<float4>* shadow,
                    std::vector<float4>* ao, std::vector<float4>* diffuse) {
  // One uniform point of the square area light per shadow ray.
  const glm::vec3 light = f.light;
  const float side = f.side;
  std::mt19937 rng(1234);
  std::uniform_real_distribution<float> U(0.f, 1.f);
  for (size_t i = 0; i < ph.prim.size(); ++i) {
    if (ph.prim[i] == HIT_NONE) continue;
    const float4& a = prim_rays[2 * i];
    const float4& b = prim_rays[2 * i + 1];
    glm::vec3 o(a.x, a.y, a.z), d(b.x, b.y, b.z);
    glm::vec3 p = o + ph.t[i] * d;
    const glm::uvec3& t = m.tri[ph.prim[i]];
    glm::vec3 n = glm::cross(m.pos[t.y] - m.pos[t.x], m.pos[t.z] - m.pos[t.x]);
    float nl = glm::length(n);
    if (!(nl > 0.f)) continue;
    n /= nl;
    if (glm::dot(n, d) > 0.f) n = -n;
    V3 po = offset_ray_origin(v3(p.x, p.y, p.z), v3(n.x, n.y, n.z));
    glm::vec3 y = light + glm::vec3((U(rng) - 0.5f) * side, 0.f, (U(rng) - 0.5f) * side);
    glm::vec3 ls = y - glm::vec3(po.x, po.y, po.z);
    shadow->push_back(make_float4(po.x, po.y, po.z, 0.f));
    shadow->push_back(make_float4(ls.x, ls.y, ls.z, 1.f));
    // Cosine-weighted hemisphere direction (Malley's method) in the frame of n.
    float u1 = U(rng), u2 = U(rng);
    float r = std::sqrt(u1), phi = 6.2831853f * u2;
    Frame bf = frame_from_normal(v3(n.x, n.y, n.z));
    V3 w = frame_to_world(bf, v3(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.f, 1.f - u1))));
    ao->push_back(make_float4(po.x, po.y, po.z, 0.f));
    ao->push_back(make_float4(w.x, w.y, w.z, ao_radius));
    // Diffuse bounce: an independent cosine direction, closest hit, unbounded.
    float v1 = U(rng), v2 = U(rng);
    float rr = std::sqrt(v1), ph2 = 6.2831853f * v2;
    V3 wd = frame_to_world(bf, v3(rr * std::cos(ph2), rr * std::sin(ph2), std::sqrt(std::max(0.f, 1.f - v1))));
    diffuse->push_back(make_float4(po.x, po.y, po.z, 0.f));
    diffuse->push_back(make_float4(wd.x, wd.y, wd.z, 3.0e38f));
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"spmmrt (PoCL) versus Embree 3: build and trace"};
  int bin_sample = BvhBuildOptions{}.bin_sample;
  std::string gltf;
  int mesh_grid = 0;
  bool use_scene_light = false;
  std::string prefetch_mode = "auto";
  int nu = 1024, nv = 512, width = 512, height = 512, threads = 2, max_leaf = 4, merge_leaf = BvhBuildOptions{}.merge_leaf;
  std::string variant_opts;
  std::vector<size_t> variant_launch;
  int build_reps = 3;
  int variant_merge_leaf = -1, sah_block = 0, variant_sah_block = -1;
  double merge_ratio = BvhBuildOptions{}.merge_ratio, variant_merge_ratio = -1;
  float ao_frac = 0.1f;
  std::vector<std::string> dumps;
  std::string dump_dir;
  bool host_ref = true, stats = false;
  int reps = 3;
  app.add_option("--gltf", gltf, "glTF scene (default: synthetic bumpy sphere)");
  app.add_option("--mesh-grid", mesh_grid,
                 "with --gltf: the benchmark suite's Figure-6(b) scene instead, the built-in Cornell box with this "
                 "many copies of the glTF mesh on its floor (new vertices, no instancing; bunny-grid16 of "
                 "spmmrt bench)")
      ->check(CLI::Range(1, 256));
  app.add_flag("--scene-light", use_scene_light,
               "shadow rays to the scene's emissive triangles (their bounds as a square light just below them: the "
               "ceiling lamp of a Cornell box) instead of a light above the scene's bounds, which in a closed room "
               "is behind the ceiling");
  app.add_option("--prefetch", prefetch_mode,
                 "Wide8 tracers: prefetch pushed BVH children (-DSPMM_PREFETCH_NODES=1): auto = the device "
                 "policy's rule for this scene's triangle count (the renderer's), on, off")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  app.add_option("--nu", nu, "synthetic sphere segments around");
  app.add_option("--nv", nv, "synthetic sphere rings");
  app.add_option("--width", width);
  app.add_option("--height", height);
  app.add_option("--threads", threads, "Embree / host threads (PoCL: POCL_MAX_PTHREAD_COUNT)");
  app.add_option("--max-leaf", max_leaf);
  app.add_option("--variant-opts", variant_opts,
                 "also trace the Wide8 BVH with trace.cl built with these extra options (A/B of a kernel variant, "
                 "reported as pocl_wide8_variant)");
  app.add_option("--variant-launch", variant_launch,
                 "also trace the Wide8 BVH with this launch shape: work-group size and rays per work-item "
                 "(e.g. 64,1; the base tracers take the device policy's, reported as trace_launch)")
      ->expected(2)
      ->delimiter(',')
      ->check(CLI::PositiveNumber);
  app.add_option("--variant-merge-leaf", variant_merge_leaf,
                 "also trace a Wide8 BVH built with this merge_leaf (reported as pocl_wide8_variant)");
  app.add_option("--merge-ratio", merge_ratio, "Wide8: merge only where count <= ratio x subtree SAH cost");
  app.add_option("--variant-merge-ratio", variant_merge_ratio, "merge_ratio of the variant BVH");
  app.add_option("--bin-sample", bin_sample, "nodes of >= 16 x this many triangles bin a regular sample of this size (0 = all)");
  app.add_option("--sah-block", sah_block, "Wide8: SAH intersection cost per block of this many triangles (0 = layout default)");
  app.add_option("--variant-sah-block", variant_sah_block, "sah_block of the variant BVH");
  app.add_option("--merge-leaf", merge_leaf, "Wide8: merge subtrees of at most this many triangles into a leaf lane");
  app.add_option("--ao-radius", ao_frac, "AO ray length as a fraction of the bounding radius");
  app.add_option("--rays", dumps, "extra ray dump file(s) to trace (see perf_util.h)");
  app.add_option("--dump-rays", dump_dir, "write the generated rays as dumps into this folder");
  app.add_flag("!--no-host", host_ref, "skip the host C++ traversal reference");
  app.add_flag("--stats", stats,
               "per ray kind: node visits, leaf lanes and triangle tests per ray of both layouts (host counting "
               "build of the traversal header, untimed)");
  app.add_option("--build-reps", build_reps, "interleaved builds of the Wide8 BVH and Embree's scene (best reported)");
  app.add_option("--reps", reps, "timed repetitions per tracer and ray kind (best is reported)");
  CLI11_PARSE(app, argc, argv);
  try {
    if (use_scene_light && gltf.empty()) throw InputError("--scene-light needs a scene with emitters (--gltf)");
    perf::TriMesh m;
    Scene scene;  // the glTF or benchmark scene, for --scene-light
    if (mesh_grid > 0) {
      if (gltf.empty()) throw InputError("--mesh-grid needs --gltf (the mesh to copy)");
      scene = bench::cornell_mesh_grid(load_gltf(gltf, LoadOptions{false}), mesh_grid).scene;
      m = perf::tri_mesh_of(scene, "cornell_" + perf::file_name(gltf) + "_grid" + std::to_string(mesh_grid));
    } else if (!gltf.empty()) {
      scene = load_gltf(gltf, LoadOptions{false});
      m = perf::tri_mesh_of(scene, perf::file_name(gltf));
    } else {
      m = perf::make_bumpy_sphere(nu, nv);
    }
    json out;
    out["scene"] = m.name;
    out["triangles"] = m.tri.size();
    out["threads"] = threads;
    out["reps"] = reps;
    out["image"] = {width, height};

    // Builds.
    BvhBuildOptions bo;
    bo.threads = threads;
    bo.max_leaf = max_leaf;
    BvhData ours = build_bvh(m.pos, m.tri, bo);
    bo.layout = BvhLayout::Wide8;
    bo.merge_leaf = merge_leaf;
    bo.merge_ratio = merge_ratio;
    bo.sah_block = sah_block;
    bo.bin_sample = bin_sample;
    BvhData ours8 = build_bvh(m.pos, m.tri, bo);
    EmbreeScene emb = embree_build(m, threads);
    // Build times: ours (Wide8, the CPU layout) and Embree's scene build interleaved, best of
    // build_reps each (the first builds of a process also pay page faults and thread start-up).
    double ours8_best = ours8.build_ms, emb_best = emb.build_ms;
    for (int rep = 1; rep < build_reps; ++rep) {
      ours8_best = std::min(ours8_best, build_bvh(m.pos, m.tri, bo).build_ms);
      EmbreeScene again = embree_build(m, threads, emb.dev);
      emb_best = std::min(emb_best, again.build_ms);
      rtcReleaseScene(again.scene);
    }
    const bool variant_bvh = variant_merge_leaf >= 0 || variant_merge_ratio >= 0 || variant_sah_block >= 0;
    const bool variant = !variant_opts.empty() || variant_bvh || !variant_launch.empty();
    BvhData ours8v;
    if (variant_bvh) {
      if (variant_merge_leaf >= 0) bo.merge_leaf = variant_merge_leaf;
      if (variant_merge_ratio >= 0) bo.merge_ratio = variant_merge_ratio;
      if (variant_sah_block >= 0) bo.sah_block = variant_sah_block;
      ours8v = build_bvh(m.pos, m.tri, bo);
    }
    EmbreeSah esah = embree_builder_sah(emb.dev, m, max_leaf, 1);
    EmbreeSah esah8 = embree_builder_sah(emb.dev, m, max_leaf, ours8.sah_block);
    out["build"] = {{"spmmrt_ms", ours.build_ms},
                    {"embree_scene_medium_ms", emb.build_ms},
                    {"embree_builder_bvh2_ms", esah.build_ms},
                    {"ratio_spmmrt_over_embree_scene", ours.build_ms / emb.build_ms},
                    {"spmmrt_mtris_per_s", m.tri.size() / (ours.build_ms * 1e3)},
                    {"embree_mtris_per_s", m.tri.size() / (emb.build_ms * 1e3)},
                    {"spmmrt_bytes_per_triangle", ours.bytes_per_triangle()},
                    {"spmmrt_depth", ours.depth},
                    {"spmmrt_wide8_ms", ours8.build_ms},
                    {"build_reps", build_reps},
                    {"spmmrt_wide8_best_ms", ours8_best},
                    {"embree_scene_medium_best_ms", emb_best},
                    {"ratio_spmmrt_wide8_over_embree_best", ours8_best / emb_best},
                    {"spmmrt_wide8_bytes_per_triangle", ours8.bytes_per_triangle()},
                    {"spmmrt_wide8_depth", ours8.depth},
                    {"spmmrt_wide8_sah_cost", ours8.sah_cost},
                    {"spmmrt_wide8_merge_leaf", merge_leaf}};
    if (variant_bvh)
      out["build"]["variant_wide8_bytes_per_triangle"] = ours8v.bytes_per_triangle();
    out["sah"] = {{"spmmrt", ours.sah_cost},
                  {"embree_builder_bvh2", esah.sah},
                  {"ratio_spmmrt_over_embree", ours.sah_cost / esah.sah},
                  {"note", "C_trav = C_isect = 1, normalised by root area, binary tree, max leaf " +
                               std::to_string(max_leaf) + "; Embree via rtcBuildBVH MEDIUM"},
                  {"wide8_binary", {{"spmmrt", ours8.binary_sah},
                                    {"embree_builder", esah8.sah},
                                    {"ratio_spmmrt_over_embree", ours8.binary_sah / esah8.sah},
                                    {"sah_block", ours8.sah_block},
                                    {"note", "the binary tree the Wide8 layout is collapsed from; C_isect = 1 per block of "
                                             "sah_block triangles (Embree: sahBlockSize)"}}}};

    View f;
    f.lo = ours.bounds_min;
    f.hi = ours.bounds_max;
    f.c = 0.5f * (f.lo + f.hi);
    f.radius = 0.5f * glm::length(f.hi - f.lo);
    f.light = f.c + glm::vec3(0.3f, 2.f, 0.2f) * f.radius;  // above the bounds, side 0.4 x radius
    f.side = 0.4f * f.radius;
    if (use_scene_light && !scene_light(scene, &f))
      throw InputError("--scene-light: the scene has no emissive triangles");
    out["shadow_light"] = {{"center", {f.light.x, f.light.y, f.light.z}}, {"side", f.side},
                           {"from_scene", use_scene_light}};

    ClTracer cl, cl8, cl8v;
    // The tracers launched and compiled as the device policy says for this device: its launch
    // shape for the trace kernels and, for Wide8, its traversal options for this scene. The
    // variant gets these and its own options, unless its own set SPMM_PREFETCH_NODES (e.g.
    // "-DSPMM_PREFETCH_NODES=0": the A/B of the prefetch), and --variant-launch's shape.
    clx::DeviceInfo di;
    {
      const cl::Device d = first_device();
      const cl_device_type dt = d.getInfo<CL_DEVICE_TYPE>();
      di.type = (dt & CL_DEVICE_TYPE_GPU) ? "gpu" : (dt & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator" : "cpu";
      di.max_work_group_size = d.getInfo<CL_DEVICE_MAX_WORK_GROUP_SIZE>();
    }
    clx::DevicePolicy pol = clx::policy_for(di);
    pol.bvh_layout = "wide8";
    for (ClTracer* t : {&cl, &cl8, &cl8v}) {
      t->local = pol.trace_local_size;
      t->per_item = pol.trace_items_per_work_item;
    }
    if (!variant_launch.empty()) {
      cl8v.local = variant_launch[0];
      cl8v.per_item = variant_launch[1];
    }
    out["trace_launch"] = {{"local_size", cl8.local}, {"rays_per_item", cl8.per_item}};
    if (variant) out["variant_launch"] = {{"local_size", cl8v.local}, {"rays_per_item", cl8v.per_item}};
    cl.init(ours);
    const bool prefetch =
        prefetch_mode == "auto" ? clx::prefetch_bvh_nodes(pol, m.tri.size()) : prefetch_mode == "on";
    const std::string wide8_opts = prefetch ? "-DSPMM_PREFETCH_NODES=1" : "";
    cl8.init(ours8, wide8_opts);
    if (variant)
      cl8v.init(variant_bvh ? ours8v : ours8,
                variant_opts.find("SPMM_PREFETCH_NODES") != std::string::npos ? variant_opts
                                                                               : wide8_opts + " " + variant_opts,
                variant_bvh ? nullptr : &cl8);
    out["wide8_opts"] = wide8_opts;
    out["opencl_device"] = cl.device_name;
    out["opencl_build_ms"] = cl.build_ms;

    struct Kind {
      std::string name;
      std::vector<float4> rays;
      bool occlusion;
    };
    std::vector<Kind> kinds;
    kinds.push_back({"primary", primary_rays(f, width, height), false});
    // Reference primary hits (Embree) generate the secondary rays, so all tracers see the same.
    Hits eprim;
    embree_trace(emb, kinds[0].rays, false, threads, &eprim);
    Kind sh{"shadow", {}, true}, ao{"ao", {}, true}, dif{"diffuse", {}, false};
    secondary_rays(m, f, kinds[0].rays, eprim, ao_frac * f.radius, &sh.rays, &ao.rays, &dif.rays);
    kinds.push_back(std::move(sh));
    kinds.push_back(std::move(ao));
    kinds.push_back(std::move(dif));
    for (const std::string& path : dumps) {
      perf::RayDump d = perf::read_ray_dump(path);
      kinds.push_back({"dump:" + path, std::move(d.rays), d.kind == perf::RAYDUMP_OCCLUSION});
    }
    if (!dump_dir.empty())
      for (const Kind& k : kinds) {
        if (k.name.rfind("dump:", 0) == 0) continue;
        perf::RayDump d;
        d.kind = k.occlusion ? perf::RAYDUMP_OCCLUSION : perf::RAYDUMP_CLOSEST;
        d.rays = k.rays;
        perf::write_ray_dump(dump_dir + "/" + k.name + ".rays", d);
      }

    bool all_valid = true;
    json jk = json::array();
    for (const Kind& k : kinds) {
      size_t n = k.rays.size() / 2;
      Hits he;
      embree_trace(emb, k.rays, k.occlusion, threads, &he);  // warm-up
      // The OpenCL tracers of this run (A, then the variant, if any).
      std::vector<std::pair<std::string, ClTracer*>> tracers = {{"pocl_bvh2", &cl}, {"pocl_wide8", &cl8}};
      if (variant) tracers.push_back({"pocl_wide8_variant", &cl8v});
      std::vector<ClTracer::Job> jobs;
      for (auto& t : tracers) jobs.push_back(t.second->prepare(k.rays, k.occlusion));
      Hits hh2, hh8;
      double ems = 1e30, hms2 = 1e30, hms8 = 1e30;
      for (int rep = 0; rep < reps; ++rep) {  // interleaved, best of reps for each tracer
        ems = std::min(ems, embree_trace(emb, k.rays, k.occlusion, threads, &he));
        // Every other rep in reverse order, so that no tracer always follows the same one.
        for (size_t i = 0; i < jobs.size(); ++i) {
          const size_t t = rep % 2 ? jobs.size() - 1 - i : i;
          tracers[t].second->time_once(jobs[t]);
        }
        if (host_ref) {
          hms2 = std::min(hms2, host_trace(ours, k.rays, k.occlusion, threads, &hh2));
          hms8 = std::min(hms8, host_trace(ours8, k.rays, k.occlusion, threads, &hh8));
        }
      }
      size_t ehits = 0;
      for (size_t i = 0; i < n; ++i) ehits += k.occlusion ? he.occ[i] : (he.prim[i] != HIT_NONE);
      json r = {{"kind", k.name},
                {"rays", n},
                {"embree_hit_fraction", n ? double(ehits) / n : 0.0},
                {"embree_mrays_per_s", n / (ems * 1e3)}};
      // Each spmmrt tracer: validated against Embree before its rate is printed.
      auto report = [&](const std::string& name, double ms, const Hits& h) {
        size_t agree = 0;
        for (size_t i = 0; i < n; ++i)
          agree += k.occlusion ? (he.occ[i] == h.occ[i]) : (he.prim[i] == h.prim[i]);
        double agreement = n ? double(agree) / n : 1.0;
        bool valid = agreement > 0.999;
        all_valid = all_valid && valid;
        r[name] = {{"agreement", agreement}, {"valid", valid}};
        if (valid) {
          r[name]["mrays_per_s"] = n / (ms * 1e3);
          r[name]["ratio_over_embree"] = ems / ms;
        }
      };
      for (size_t t = 0; t < jobs.size(); ++t) {
        Hits h;
        tracers[t].second->read(jobs[t], &h);
        report(tracers[t].first, jobs[t].best_ms, h);
      }
      if (host_ref) {
        report("host_cpp_bvh2", hms2, hh2);
        report("host_cpp_wide8", hms8, hh8);
      }
      if (stats)
        for (const BvhData* b : {&ours, &ours8}) {
          const BvhTraversalStats st = bvh_traversal_stats(*b, k.rays, k.occlusion);
          r["stats"][b == &ours ? "bvh2" : "wide8"] = {{"nodes_per_ray", st.nodes_per_ray},
                                                       {"leaves_per_ray", st.leaves_per_ray},
                                                       {"tris_per_ray", st.tris_per_ray},
                                                       {"hit_fraction", st.hit_fraction}};
        }
      jk.push_back(r);
    }
    out["trace"] = jk;
    out["valid"] = all_valid;
    std::cout << out.dump(2) << "\n";
    rtcReleaseScene(emb.scene);
    rtcReleaseDevice(emb.dev);
    return all_valid ? 0 : 1;
  } catch (const cl::Error& e) {
    std::cerr << "embree_compare: OpenCL error in " << e.what() << " (" << e.err() << ")\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "embree_compare: " << e.what() << "\n";
    return 2;
  }
}
