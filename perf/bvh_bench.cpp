// BVH build benchmark: build time, throughput, memory and SAH cost of the spmmrt binned SAH
// builder on the shared bunny and a synthetic >= 1M triangle bumpy sphere. Prints JSON.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <iostream>

#include "bvh/bvh.h"
#include "perf_util.h"

using namespace spmmrt;

int main(int argc, char** argv) {
  CLI::App app{"spmmrt BVH build benchmark"};
  std::vector<std::string> scenes;
  std::string bunny = std::string(SPMMRT_SHARED_SCENES) + "/stanford-bunny/stanford-bunny.gltf";
  int nu = 1024, nv = 512, threads = 2, max_leaf = 4, bins = 16, reps = 3;
  BvhBuildOptions defaults;
  int merge_leaf = defaults.merge_leaf;
  int bin_sample = defaults.bin_sample;
  double merge_ratio = defaults.merge_ratio;
  int sah_block = defaults.sah_block;
  std::string layout = "wide8";
  app.add_option("--gltf", bunny, "glTF scene to build (default: the shared bunny)");
  app.add_option("--nu", nu, "synthetic sphere segments around");
  app.add_option("--nv", nv, "synthetic sphere rings");
  app.add_option("--threads", threads, "builder threads");
  app.add_option("--max-leaf", max_leaf, "max triangles per leaf");
  app.add_option("--bins", bins, "SAH bins");
  app.add_option("--reps", reps, "builds per mesh (best time reported)");
  app.add_option("--layout", layout, "device layout: wide8 (CPU) or bvh2 (GPU)")
      ->check(CLI::IsMember({"wide8", "bvh2"}));
  app.add_option("--merge-leaf", merge_leaf, "Wide8: merge subtrees of at most this many triangles");
  app.add_option("--merge-ratio", merge_ratio, "Wide8: merge only where count <= ratio x subtree SAH");
  app.add_option("--bin-sample", bin_sample, "nodes of >= 16 x this many triangles bin a regular sample of this size (0 = all)");
  app.add_option("--sah-block", sah_block, "SAH intersection cost per block of this many triangles (0 = layout default)");
  app.add_option("--scene", scenes, "extra glTF scenes to build");
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<perf::TriMesh> meshes;
    meshes.push_back(perf::load_gltf_triangles(bunny));
    meshes.push_back(perf::make_bumpy_sphere(nu, nv));
    for (const std::string& g : scenes) meshes.push_back(perf::load_gltf_triangles(g));
    nlohmann::json out = nlohmann::json::array();
    for (const perf::TriMesh& m : meshes) {
      BvhBuildOptions o;
      o.threads = threads;
      o.max_leaf = max_leaf;
      o.bins = bins;
      o.layout = layout == "bvh2" ? BvhLayout::Bvh2 : BvhLayout::Wide8;
      o.merge_leaf = merge_leaf;
      o.merge_ratio = merge_ratio;
      o.sah_block = sah_block;
      o.bin_sample = bin_sample;
      BvhData best;
      for (int r = 0; r < reps; ++r) {
        BvhData b = build_bvh(m.pos, m.tri, o);
        if (r == 0 || b.build_ms < best.build_ms) best = std::move(b);
      }
      out.push_back({{"mesh", m.name},
                     {"triangles", m.tri.size()},
                     {"threads", threads},
                     {"max_leaf", max_leaf},
                     {"bins", bins},
                     {"build_ms", best.build_ms},
                     {"mtris_per_s", m.tri.size() / (best.build_ms * 1e3)},
                     {"phases_ms", {{"refs", best.phases.refs_ms},
                                    {"tree", best.phases.tree_ms},
                                    {"flatten", best.phases.flatten_ms},
                                    {"triangles", best.phases.triangles_ms}}},
                     {"layout", layout},
                     {"merge_leaf", merge_leaf},
                     {"merge_ratio", merge_ratio},
                     {"sah_block", best.sah_block},
                     {"bin_sample", bin_sample},
                     {"binary_sah_cost", best.binary_sah},
                     {"nodes", best.nodes.size() + best.nodes8.size()},
                     {"leaves", best.leaves},
                     {"depth", best.depth},
                     {"bytes", best.bytes()},
                     {"bytes_per_triangle", best.bytes_per_triangle()},
                     {"sah_cost", best.sah_cost}});
    }
    std::cout << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "bvh_bench: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
