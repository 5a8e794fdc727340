// Slot-weight lookup benchmark (issue 5; docs/perf/HOIST-AND-SLOTS.md): the compact-grid search
// for the Delaunay triangle of a projected direction (kernels/spmm/slots.h slot_weights_grid,
// OptiX SPMM paper section 4.2, eq. 8; Lagae & Dutre 2008) against the hemicube table of
// precomputed slot ids + barycentric weights (the paper's future work, section 6), nearest cell
// (PackOptions::hemicube_exact = false) and exact (the cell's triangle re-evaluated), at
// hemicube_n 32 / 64 / 128 / 256.
//
//  1. Device throughput: a small kernel (built with clx::Context::build_source, including
//     "spmm/slots.h") calls slot_weights, the lookup the renderer runs, for M directions
//     uniformly distributed in solid angle on the upper hemisphere (z ~ U[0, 1], phi ~ U[0, 2 pi):
//     grazing included, ~26% of them beyond the 75 deg hull of the Bonn slots). Device time of
//     each launch from OpenCL profiling; median of --launches launches, configurations
//     interleaved launch by launch. The timed launches write one word per direction (a hash of
//     ids and weights); a "floor" kernel that only reads the direction and writes one word gives
//     the memory/launch cost every configuration pays, and two kernels that stop after the
//     first stages of the grid lookup (projection; projection + radial hull projection) show
//     where the grid lookup's time goes.
//  2. Error against an independent host oracle in double: the direction projected in double
//     (triangulation.h project_direction), moved onto the hull by the fp64 build of the same
//     radial hull projection (slots.h spmm_clamp_to_hull, the definition of the answer beyond
//     the hull), then a brute-force search over ALL Delaunay triangles of triangulate_slots
//     with barycentric coordinates from signed areas in double (no grid, no float records).
//  3. Table memory of each option (PackedSpmm tables geom / grid / hemi).
//  4. End to end: ms/frame of the built-in SPMM Cornell box (host/bench/scenes.h cornell_spmm:
//     area light, AO, N_PCA 4) with RenderSettings::spmm_hemicube false vs true, interleaved.
//   slots_bench [--dirs M] [--launches N] [--hemi-n 32,64,128,256] [--res WxH] [--frames N]
//               [--json FILE] [--device D]
//
// fp64 build of the kernel headers in this translation unit (brief: "fp64 of the same header");
// no kernel-header type appears in the interfaces of the renderer used here.
#define SPMM_REAL double

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/scenes.h"
#include "cl/device.h"
#include "render/renderer.h"
#include "spmm/pack.h"
#include "spmm/slots.h"
#include "spmm/triangulation.h"

using namespace spmmrt;
using namespace spmmrt::spmm;

namespace {

const char* kSource = R"CLC(
#include "spmm/slots.h"
/* mode 0: timed (one word per direction), 1: full output for the error check,
 * 2: floor (read the direction, write one word; no lookup), 3: projection only (spmm_project),
 * 4: projection + radial hull projection (spmm_clamp_to_hull): the parts of the grid lookup. */
__kernel void slot_bench(__global const DevSpmmDesc* descs, SPMM_KERNEL_PARAMS,
                         __global const float4* dirs, uint n, uint mode,
                         __global uint* out_hash, __global float4* out_w, __global uint4* out_id) {
  SPMM_TABLES_INIT
  uint i = get_global_id(0);
  if (i >= n) return;
  float4 a = dirs[i];
  if (mode == 2u) {
    out_hash[i] = as_uint(a.x) ^ as_uint(a.y) ^ as_uint(a.z);
    return;
  }
  DevSpmmDesc d = descs[0];
  if (mode >= 3u) {
    V2 p = spmm_project(v3(a.x, a.y, a.z), d.projection);
    if (mode == 4u) p = spmm_clamp_to_hull(SPMM_TABLES, &d, p);
    out_hash[i] = as_uint((float)p.x) ^ as_uint((float)p.y);
    return;
  }
  uint ids[3];
  real w[3];
  slot_weights(SPMM_TABLES, &d, v3(a.x, a.y, a.z), ids, w);
  if (mode == 1u) {
    out_w[i] = (float4)((float)w[0], (float)w[1], (float)w[2], 0.0f);
    out_id[i] = (uint4)(ids[0], ids[1], ids[2], 0u);
  } else {
    out_hash[i] = ids[0] ^ (ids[1] << 10) ^ (ids[2] << 20) ^ as_uint((float)w[0]) ^ as_uint((float)w[1]);
  }
}
)CLC";

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string loadavg() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

struct Config {
  std::string name;
  bool hemicube = false, exact = false;
  uint32_t mode = 0;  // kernel mode of the timed launches (0 lookup, 2 floor, 3 project, 4 + clamp)
  uint32_t n = 0;
  PackedSpmm packed;
  std::vector<cl::Memory> keep;
  cl::Kernel k;
  std::vector<double> ms;
  uint64_t table_bytes = 0;  // bytes of the tables this lookup reads
};

struct Ref {
  uint32_t id[3];
  double w[3];
};

// Oracle (see the file comment). T: the Delaunay triangulation in double; tab/desc: the packed
// hull records for the fp64 radial hull projection.
Ref oracle(const Triangulation& T, const SpmmTables& tab, const DevSpmmDesc* desc, const float4& d,
           bool* outside) {
  const P2 p0 = project_direction({d.x, d.y, d.z}, T.projection);
  const V2 q2 = spmm_clamp_to_hull(tab, desc, v2(p0.x, p0.y));
  const P2 q{q2.x, q2.y};
  *outside = (q.x != p0.x || q.y != p0.y);
  Ref best{};
  double best_min = -1e300;
  for (const auto& t : T.tris) {
    const P2 a = T.points[t[0]], b = T.points[t[1]], c = T.points[t[2]];
    const double A = signed_area(a, b, c);
    const double l0 = signed_area(q, b, c) / A, l1 = signed_area(a, q, c) / A, l2 = signed_area(a, b, q) / A;
    const double mn = std::min({l0, l1, l2});
    if (mn > best_min) {
      best_min = mn;
      best = Ref{{t[0], t[1], t[2]}, {l0, l1, l2}};
      if (mn >= 0) break;  // the enclosing triangle (Delaunay triangles do not overlap)
    }
  }
  spmm_weights_normalize(best.w);
  return best;
}

// max over slot ids of |w_dev(slot) - w_ref(slot)| (weights as sparse vectors over the slots).
double weight_error(const Ref& r, const uint4& id, const float4& w) {
  const uint32_t di[3] = {id.x, id.y, id.z};
  const double dw[3] = {w.x, w.y, w.z};
  double e = 0;
  for (int i = 0; i < 3; ++i) {  // slots of the reference
    double v = 0;
    for (int j = 0; j < 3; ++j)
      if (di[j] == r.id[i]) v += dw[j];
    e = std::max(e, std::fabs(v - r.w[i]));
  }
  for (int j = 0; j < 3; ++j) {  // slots of the device answer that the reference lacks
    bool in_ref = di[j] == r.id[0] || di[j] == r.id[1] || di[j] == r.id[2];
    if (!in_ref) e = std::max(e, std::fabs(dw[j]));
  }
  return e;
}

bool same_triangle(const Ref& r, const uint4& id) {
  uint32_t a[3] = {r.id[0], r.id[1], r.id[2]}, b[3] = {id.x, id.y, id.z};
  std::sort(a, a + 3);
  std::sort(b, b + 3);
  return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"slots_bench: SPMM slot weights, grid search vs hemicube tables"};
  size_t ndirs = 4u << 20;
  int launches = 5, frames = 10;
  std::string hemi_arg = "32,64,128,256", res = "512x512", json_file, device;
  app.add_option("--dirs", ndirs, "directions per launch")->capture_default_str()->check(CLI::Range(size_t(64), size_t(1) << 26));
  app.add_option("--launches", launches, "timed launches per configuration")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--hemi-n", hemi_arg, "hemicube sizes, comma separated")->capture_default_str();
  app.add_option("--res", res, "end-to-end resolution WxH")->capture_default_str();
  app.add_option("--frames", frames, "end-to-end timed frames per variant (0: skip)")->capture_default_str()->check(CLI::Range(0, 100000));
  app.add_option("--json", json_file, "write the figures as JSON");
  app.add_option("--device", device, "OpenCL device selector");
  CLI11_PARSE(app, argc, argv);
  int w = 0, h = 0;
  if (std::sscanf(res.c_str(), "%dx%d", &w, &h) != 2 || w < 1 || h < 1) {
    std::cerr << "slots_bench: --res must be WxH, got \"" << res << "\"\n";
    return 1;
  }
  std::vector<uint32_t> hemi_ns;
  {
    std::stringstream ss(hemi_arg);
    std::string t;
    while (std::getline(ss, t, ',')) {
      const int n = std::atoi(t.c_str());
      if (n < 1 || n > 4096) {
        std::cerr << "slots_bench: --hemi-n: " << t << " not in 1..4096\n";
        return 1;
      }
      hemi_ns.push_back(uint32_t(n));
    }
  }
  try {
    auto ctx = clx::Context::create(device);
    ctx->set_quiet(true);
    nlohmann::json out;
    out["device"] = ctx->info().name;
    out["directions"] = ndirs;
    out["launches"] = launches;
    out["loadavg_start"] = loadavg();
    std::cerr << "slots_bench: " << ctx->info().name << ", " << ndirs << " directions, load " << loadavg() << "\n";

    // The built-in SPMM scene; its first SPMM (wool, Bonn slots) is the material of the
    // lookup benchmark (all presets share the slot set, so the tables are the same).
    bench::BenchScene bs = bench::cornell_spmm();
    const spmm::Material& mat = bs.spmms.at(0);
    const Triangulation T = triangulate_slots(mat.slots, Projection::Equidistant, "slots_bench");
    out["slots"] = mat.slots.size();
    out["triangles"] = T.tris.size();
    out["hull_edges"] = T.hull.size();

    // Directions, uniform in solid angle on the upper hemisphere.
    std::vector<float4> dirs(ndirs);
    {
      std::mt19937 rng(20261213u);
      std::uniform_real_distribution<double> U(0.0, 1.0);
      for (float4& d : dirs) {
        const double z = U(rng), phi = 2.0 * M_PI * U(rng), s = std::sqrt(std::max(0.0, 1.0 - z * z));
        d = make_float4(float(s * std::cos(phi)), float(s * std::sin(phi)), float(z), 0.0f);
      }
    }
    cl::Buffer dir_buf = ctx->upload("slots_bench_dirs", dirs.data(), dirs.size() * sizeof(float4));
    cl::Buffer hash_buf = ctx->alloc("slots_bench_hash", ndirs * sizeof(uint32_t), CL_MEM_WRITE_ONLY);
    cl::Buffer w_buf = ctx->alloc("slots_bench_w", ndirs * sizeof(float4), CL_MEM_WRITE_ONLY);
    cl::Buffer id_buf = ctx->alloc("slots_bench_id", ndirs * sizeof(uint4), CL_MEM_WRITE_ONLY);

    clx::Context::BuildReport br;
    cl::Program prog = ctx->build_source("slots_bench.cl", kSource, {"SPMM_USE_IMAGES=0", "SPMM_NPCA=4"}, &br);
    std::cerr << "  kernel built in " << br.ms << " ms (" << br.cache_kind << ")\n";

    std::vector<Config> cfgs;
    auto add = [&](const std::string& name, bool hemi, bool exact, uint32_t n, uint32_t mode) {
      Config c;
      c.name = name;
      c.hemicube = hemi;
      c.exact = exact;
      c.n = n;
      c.mode = mode;
      PackOptions po;
      po.npca = 4;
      po.hemicube = hemi;
      po.hemicube_exact = exact;
      if (hemi) po.hemicube_n = n;
      c.packed = pack_materials({&mat}, po);
      const auto used = [&](TableId t) { return c.packed.tables[t].elements * c.packed.tables[t].element_bytes; };
      c.table_bytes = mode == 2u || mode == 3u ? 0 : mode == 4u ? used(kGeom) - 64u * c.packed.descs[0].num_tris : hemi ? used(kHemi) + (exact ? used(kGeom) : 0) : used(kGeom) + used(kGrid);
      c.k = ctx->kernel(prog, "slot_bench");
      cl::Buffer db = ctx->upload("slots_bench_desc_" + name, c.packed.descs.data(), c.packed.descs.size() * sizeof(DevSpmmDesc));
      c.k.setArg(0, db);
      c.keep.push_back(db);
      for (uint32_t t = 0; t < kNumTables; ++t) {
        const PackedTable& tb = c.packed.tables[t];
        cl::Buffer b = ctx->upload("slots_bench_" + name + "_" + tb.name, tb.blob.data(), tb.blob.size());
        c.k.setArg(1 + t, b);
        c.keep.push_back(b);
      }
      c.k.setArg(10, dir_buf);
      c.k.setArg(11, cl_uint(ndirs));
      c.k.setArg(12, cl_uint(mode));
      c.k.setArg(13, hash_buf);
      c.k.setArg(14, w_buf);
      c.k.setArg(15, id_buf);
      cfgs.push_back(std::move(c));
    };
    add("grid", false, false, 0, 0u);  // cfgs[0]: the reference of the speed ratios
    add("floor", false, false, 0, 2u);
    add("project", false, false, 0, 3u);
    add("project+hull", false, false, 0, 4u);
    for (uint32_t n : hemi_ns) add("hemicube-nearest-" + std::to_string(n), true, false, n, 0u);
    for (uint32_t n : hemi_ns) add("hemicube-exact-" + std::to_string(n), true, true, n, 0u);

    const size_t ls = ctx->policy().local_size;
    const cl::NDRange global(clx::Context::round_up(ndirs, ls)), local(ls);
    auto launch_ms = [&](Config& c) {
      ctx->reset_stage_times();
      ctx->enqueue("slot_bench", c.k, global, local);
      ctx->finish();
      return ctx->stage_times().at(0).last_ms;
    };
    for (Config& c : cfgs) launch_ms(c);  // warm-up: first launch of each
    for (int r = 0; r < launches; ++r)
      for (Config& c : cfgs) c.ms.push_back(launch_ms(c));

    // Error against the oracle (computed once; the same directions for every configuration).
    std::vector<Ref> ref(ndirs);
    size_t n_outside = 0;
    {
      const SpmmTables tab = host_tables(cfgs[0].packed);
      const DevSpmmDesc* desc = &cfgs[0].packed.descs[0];
      for (size_t i = 0; i < ndirs; ++i) {
        bool outside = false;
        ref[i] = oracle(T, tab, desc, dirs[i], &outside);
        n_outside += outside;
      }
    }
    out["fraction_beyond_hull"] = double(n_outside) / double(ndirs);
    std::vector<float4> wv(ndirs);
    std::vector<uint4> iv(ndirs);
    const double grid_ms = median(cfgs[0].ms), floor_ms = median(cfgs[1].ms);
    std::printf("\n%s, %zu directions (uniform on the hemisphere, %.1f%% beyond the slot hull), device time median of %d "
                "launches, load %s -> %s\n\n",
                ctx->info().name.c_str(), ndirs, 100.0 * double(n_outside) / double(ndirs), launches,
                out["loadavg_start"].get<std::string>().c_str(), loadavg().c_str());
    std::printf("| lookup | device ms | Mdirections/s | speed vs grid | max abs weight error | mean abs weight error | "
                "different triangle | error > 1e-3 | table bytes read |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (Config& c : cfgs) {
      const double ms = median(c.ms);
      nlohmann::json row;
      row["lookup"] = c.name;
      row["hemicube_n"] = c.n;
      row["device_ms_median"] = ms;
      row["device_ms"] = c.ms;
      row["mdirs_per_s"] = double(ndirs) / (ms * 1e3);
      row["speed_vs_grid"] = grid_ms / ms;
      row["kernel_mode"] = c.mode;
      row["table_bytes_read"] = c.table_bytes;
      for (const PackedTable& t : c.packed.tables)
        if (t.name == "geom" || t.name == "grid" || t.name == "hemi") row["table_bytes"][t.name] = t.elements * t.element_bytes;
      if (c.mode != 0u) {
        static const char* what[5] = {"", "", " (read direction, write 1 word)", " (spmm_project only)",
                                      " (spmm_project + spmm_clamp_to_hull)"};
        std::printf("| %s%s | %.1f | %.1f | %.2fx | - | - | - | - | %llu |\n", c.name.c_str(), what[c.mode], ms,
                    double(ndirs) / (ms * 1e3), grid_ms / ms, (unsigned long long)c.table_bytes);
        out["lookups"].push_back(row);
        continue;
      }
      c.k.setArg(12, cl_uint(1u));
      ctx->enqueue("slot_bench_check", c.k, global, local);
      ctx->finish();
      c.k.setArg(12, cl_uint(0u));
      ctx->queue().enqueueReadBuffer(w_buf, CL_TRUE, 0, ndirs * sizeof(float4), wv.data());
      ctx->queue().enqueueReadBuffer(id_buf, CL_TRUE, 0, ndirs * sizeof(uint4), iv.data());
      double emax = 0, esum = 0;
      size_t ntri = 0, nbig = 0;
      for (size_t i = 0; i < ndirs; ++i) {
        const double e = weight_error(ref[i], iv[i], wv[i]);
        emax = std::max(emax, e);
        esum += e;
        ntri += !same_triangle(ref[i], iv[i]);
        nbig += e > 1e-3;
      }
      row["max_abs_weight_error"] = emax;
      row["mean_abs_weight_error"] = esum / double(ndirs);
      row["fraction_different_triangle"] = double(ntri) / double(ndirs);
      row["fraction_error_above_1e-3"] = double(nbig) / double(ndirs);
      out["lookups"].push_back(row);
      std::printf("| %s | %.1f | %.1f | %.2fx | %.2e | %.2e | %.4f%% | %.4f%% | %llu |\n", c.name.c_str(), ms,
                  double(ndirs) / (ms * 1e3), grid_ms / ms, emax, esum / double(ndirs), 100.0 * double(ntri) / double(ndirs),
                  100.0 * double(nbig) / double(ndirs), (unsigned long long)c.table_bytes);
    }
    std::printf("\nfloor (direction read + one word written, no lookup): %.1f ms; lookup-only ms = device ms - floor.\n"
                "project / project+hull: the first stages of the grid lookup alone (no triangle search).\n",
                floor_ms);

    // End to end: the built-in SPMM Cornell box, grid vs hemicube (renderer defaults: n 128, exact).
    if (frames > 0) {
      RenderSettings sg;
      sg.width = w;
      sg.height = h;
      sg.pipeline = "mega";  // the pipeline of the other figures in docs/perf/HOIST-AND-SLOTS.md
      RenderSettings sh = sg;
      sh.spmm_hemicube = true;
      Renderer rg(*ctx, bs.scene, sg, bs.spmms), rh(*ctx, bs.scene, sh, bs.spmms);
      Renderer* rr[2] = {&rg, &rh};
      for (Renderer* r : rr) {
        r->render_frame(false);
        r->reset();
      }
      std::vector<double> t[2];
      for (int f = 0; f < frames; ++f)
        for (int j = 0; j < 2; ++j) {
          const int i = (f % 2 == 0) ? j : 1 - j;  // G H, H G, ...
          rr[i]->render_frame(false);
          t[i].push_back(rr[i]->stats().frame_ms.back());
        }
      const Image ig = rg.resolve(), ih = rh.resolve();
      double dmax = 0, dsum = 0, peak = 0;
      for (size_t i = 0; i < ig.pixels.size(); ++i) {
        const double d = std::fabs(double(ig.pixels[i]) - double(ih.pixels[i]));
        dmax = std::max(dmax, d);
        dsum += d;
        peak = std::max(peak, double(std::fabs(ig.pixels[i])));
      }
      const double mg = median(t[0]), mh = median(t[1]);
      const PackOptions def;
      out["end_to_end"] = {{"scene", "builtin-cornell-spmm"},
                           {"resolution", {w, h}},
                           {"frames", frames},
                           {"pipeline", rg.pipeline_name()},
                           {"hemicube_n", def.hemicube_n},
                           {"hemicube_exact", def.hemicube_exact},
                           {"ms_grid", mg},
                           {"ms_hemicube", mh},
                           {"ratio_grid_over_hemicube", mg / mh},
                           {"frame_ms_grid", t[0]},
                           {"frame_ms_hemicube", t[1]},
                           {"image_max_abs_diff", dmax},
                           {"image_mean_abs_diff", dsum / double(ig.pixels.size())},
                           {"image_max_abs", peak}};
      std::printf("\nend to end (built-in SPMM Cornell box, %dx%d, area light, AO, N_PCA 4; median of %d frames, "
                  "interleaved; hemicube = renderer default n %u, exact %d):\n\n",
                  w, h, frames, def.hemicube_n, int(def.hemicube_exact));
      std::printf("| slot lookup | ms/frame |\n|---|---|\n| grid | %.1f |\n| hemicube | %.1f |\n", mg, mh);
      std::printf("\ngrid / hemicube = %.3f; image after %d frames: max |diff| %.3g, mean |diff| %.3g (peak %.3g)\n",
                  mg / mh, frames, dmax, dsum / double(ig.pixels.size()), peak);
    }
    out["loadavg_end"] = loadavg();
    if (!json_file.empty()) {
      std::ofstream f(json_file);
      if (!f) throw std::runtime_error("cannot write " + json_file);
      f << out.dump(2) << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "slots_bench: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
