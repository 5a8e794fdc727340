// Render benchmark: the built-in scene (with and without its SPMM materials) and the shared
// scenes, printed as JSON: ms per frame (median after one warm-up frame), Mrays/s per ray
// kind, device time per stage. No targets here; docs/PERFORMANCE.md records the figures.
//   render_bench [--frames N] [--res WxH] [--shared DIR] [--device D]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iostream>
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
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::max(1, std::atoi(argv[++i]));
    else if (a == "--res" && i + 1 < argc) std::sscanf(argv[++i], "%dx%d", &w, &h);
    else if (a == "--shared" && i + 1 < argc) shared = argv[++i];
    else if (a == "--device" && i + 1 < argc) device = argv[++i];
    else {
      std::cerr << "usage: render_bench [--frames N] [--res WxH] [--shared DIR] [--device D]\n";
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
      Renderer r(*ctx, scene, rs, std::move(spmms));
      r.render_frame(true);  // warm-up: first launch of this shape
      r.reset();
      ctx->reset_stage_times();
      for (int f = 0; f < frames; ++f) r.render_frame(true);
      nlohmann::json j = nlohmann::json::parse(stats_json(r, 0.0));
      nlohmann::json row;
      row["scene"] = c.name;
      row["triangles"] = r.scene().triangles.size();
      row["variant"] = j["variant"];
      row["ms_per_frame_median"] = j["ms_per_frame_median"];
      row["fps"] = 1000.0 / j["ms_per_frame_median"].get<double>();
      row["mrays_per_s"] = j["mrays_per_s"];
      row["device_ms_per_stage"] = j["device_ms_per_stage"];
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
