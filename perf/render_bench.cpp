// Render benchmark: the built-in scene (with and without its SPMM materials) and the shared
// scenes, printed as JSON: ms per frame (median after one warm-up frame), Mrays/s per ray
// kind, device time per stage. No targets here; docs/PERFORMANCE.md records the figures.
//   render_bench [--frames N] [--res WxH] [--shared DIR] [--device D] [--pipeline P] [--variant-launch L,N]
//                [--variant-kernel-dir DIR]
// --variant-launch: a second renderer per scene whose traversal kernels take this launch shape
// (DevicePolicy::trace_local_size L, trace_items_per_work_item N); --variant-kernel-dir: a second
// renderer whose kernels are compiled from the sources in DIR (e.g. `git archive` of an older
// commit's kernels/); either way its frames alternate with the base renderer's in one process
// (the same-process A/B of docs/PERFORMANCE.md); reported as
// variant_ms_per_frame_median and variant_over_base (device stage times are then left out:
// both renderers' launches share the context's stage clock).
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cl/device.h"
#include "render/renderer.h"
#include "render/spmm_binding.h"

using namespace spmmrt;

int main(int argc, char** argv) {
  int frames = 20, w = 512, h = 512;
  std::string shared = SPMMRT_SHARED_SCENES, device = "";
  size_t vlocal = 0, vitems = 0;
  std::string pipeline = "auto", vkernels;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::max(1, std::atoi(argv[++i]));
    else if (a == "--res" && i + 1 < argc) std::sscanf(argv[++i], "%dx%d", &w, &h);
    else if (a == "--shared" && i + 1 < argc) shared = argv[++i];
    else if (a == "--device" && i + 1 < argc) device = argv[++i];
    else if (a == "--pipeline" && i + 1 < argc) pipeline = argv[++i];
    else if (a == "--variant-launch" && i + 1 < argc && std::sscanf(argv[++i], "%zu,%zu", &vlocal, &vitems) == 2 &&
             vlocal > 0 && vitems > 0) continue;
    else if (a == "--variant-kernel-dir" && i + 1 < argc) vkernels = argv[++i];
    else {
      std::cerr << "usage: render_bench [--frames N] [--res WxH] [--shared DIR] [--device D] [--pipeline mega|wavefront|auto] "
                   "[--variant-launch L,N] [--variant-kernel-dir DIR]\n";
      return 1;
    }
  }
  try {
    auto ctx = clx::Context::create(device);
    ctx->set_quiet(true);
    nlohmann::json out;
    out["device"] = ctx->info().name;
    out["resolution"] = {w, h};
    out["frames"] = frames;
    struct Case {
      std::string name;
      std::string file;
      bool spmm;
      bool all_features = false;
    };
    std::vector<Case> cases = {{"builtin-cornell-spmm", "", true},
                               {"builtin-cornell-spmm-all-features-kernel", "", true, true},
                               {"builtin-cornell-lambert", "", false},
                               {"shared-cornell", shared + "/cornell-box/cornellBox-2.80-Eevee-gltf.gltf", false},
                               {"shared-spot", shared + "/spot/spot.gltf", false},
                               {"shared-bunny", shared + "/stanford-bunny/stanford-bunny.gltf", false}};
    for (const Case& c : cases) {
      Scene scene = c.file.empty() ? builtin_cornell_box() : load_gltf(c.file);
      std::vector<spmm::Material> spmms;
      if (c.spmm) spmms = bind_builtin_spmm(scene);
      RenderSettings rs;
      rs.width = w;
      rs.height = h;
      rs.all_features = c.all_features;
      rs.pipeline = pipeline;
      std::unique_ptr<Renderer> rv;  // --variant-launch, --variant-kernel-dir
      if (vitems || !vkernels.empty()) {
        const clx::DevicePolicy saved = ctx->policy();
        clx::DevicePolicy p = saved;
        if (vitems) {
          p.trace_local_size = vlocal;
          p.trace_items_per_work_item = vitems;
        }
        ctx->set_policy(p);
        ctx->set_kernel_dir(vkernels);
        rv = std::make_unique<Renderer>(*ctx, scene, rs, spmms);
        ctx->set_kernel_dir("");
        ctx->set_policy(saved);
        rv->render_frame(true);
        rv->reset();
      }
      Renderer r(*ctx, scene, rs, std::move(spmms));
      r.render_frame(true);  // warm-up: first launch of this shape
      r.reset();
      ctx->reset_stage_times();
      for (int f = 0; f < frames; ++f) {
        if (rv && f % 2) rv->render_frame(true);  // the variant first every other frame
        r.render_frame(true);
        if (rv && !(f % 2)) rv->render_frame(true);
      }
      nlohmann::json j = nlohmann::json::parse(stats_json(r, 0.0));
      nlohmann::json row;
      row["scene"] = c.name;
      row["pipeline"] = r.pipeline_name();
      row["triangles"] = r.scene().triangles.size();
      row["variant"] = j["variant"];
      row["ms_per_frame_median"] = j["ms_per_frame_median"];
      row["fps"] = 1000.0 / j["ms_per_frame_median"].get<double>();
      row["mrays_per_s"] = j["mrays_per_s"];
      if (rv) {
        const double vms = nlohmann::json::parse(stats_json(*rv, 0.0))["ms_per_frame_median"].get<double>();
        if (vitems) row["variant_launch"] = {{"local_size", vlocal}, {"items_per_work_item", vitems}};
        if (!vkernels.empty()) row["variant_kernel_dir"] = vkernels;
        row["variant_variant"] = rv->variant().key();
        row["variant_ms_per_frame_median"] = vms;
        row["variant_over_base"] = vms / j["ms_per_frame_median"].get<double>();
      } else {
        row["device_ms_per_stage"] = j["device_ms_per_stage"];
      }
      row["bvh"] = j["bvh"];
      row["compile"] = j["compile"];  // ms, cached, cache kind (cold when the PoCL cache is empty)
      out["scenes"].push_back(row);
      std::cerr << c.name << ": " << row["ms_per_frame_median"].get<double>() << " ms/frame\n";
    }
    std::cout << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "render_bench: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
