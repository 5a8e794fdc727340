// The command-line tool end to end: documented exit codes, outputs and statistics.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "common/run_spmmrt.h"
#include "image/image.h"

namespace {

const std::string kExe = spmmrt::testing::spmmrt_exe();
const std::string kTmp = std::string(SPMMRT_BINARY_DIR) + "/tests/app/tmp";

using Result = spmmrt::testing::CommandResult;
Result run(const std::string& args) { return spmmrt::testing::run_spmmrt(args); }

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override { std::system(("mkdir -p " + kTmp).c_str()); }
};

}  // namespace

TEST_F(Cli, RendersTheBuiltInSceneWithStatistics) {
  std::string out = kTmp + "/cornell.png", stats = kTmp + "/stats.json";
  Result r = run("render --spp 4 --res 64x48 --seed 3 --quiet -o " + out + " --stats " + stats);
  ASSERT_EQ(r.code, 0) << r.output;
  spmmrt::ImageMetadata meta;
  spmmrt::Image img = spmmrt::read_image(out, &meta);
  EXPECT_EQ(img.width, 64);
  EXPECT_EQ(img.height, 48);
  ASSERT_NE(meta.find(spmmrt::kMetaSamples), nullptr);
  EXPECT_EQ(*meta.find(spmmrt::kMetaSamples), "4");
  EXPECT_EQ(*meta.find(spmmrt::kMetaSeed), "3");
  std::ifstream f(stats);
  nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["frames"], 4);
  EXPECT_GT(j["mrays_per_s"]["primary"].get<double>(), 0.0);
  EXPECT_GT(j["rays"]["shadow"].get<uint64_t>(), 0u);
  EXPECT_GT(j["rays"]["ao"].get<uint64_t>(), 0u);
  EXPECT_TRUE(j["device_ms_per_stage"].contains("render_frame"));
  EXPECT_TRUE(j["bytes_per_buffer"].contains("bvh_nodes"));
  EXPECT_GT(j["bvh"]["bytes_per_triangle"].get<double>(), 0.0);
  // the built-in scene: area light, AO, SPMM boxes with the residual (all 4 PCA terms)
  EXPECT_EQ(j["variant"].get<std::string>().rfind("pt0.ar1.ao1.mi0.tx0.sp1.", 0), 0u) << j["variant"];
  EXPECT_NE(j["variant"].get<std::string>().find(".res4."), std::string::npos) << j["variant"];
}

TEST_F(Cli, WavefrontPipelineReportsItsStages) {
  // --pipeline wavefront: the same image as the megakernel (bit-identical on PoCL for this scene,
  // tests/render/test_render_wavefront.cpp) and one timed entry per stage in the statistics.
  std::string a = kTmp + "/mega.exr", b = kTmp + "/wave.exr", stats = kTmp + "/wave.json";
  ASSERT_EQ(run("render --spp 2 --res 32x24 --seed 5 --quiet --pipeline mega -o " + a).code, 0);
  Result r = run("render --spp 2 --res 32x24 --seed 5 --quiet --pipeline wavefront -o " + b + " --stats " + stats);
  ASSERT_EQ(r.code, 0) << r.output;
  spmmrt::Image ia = spmmrt::read_image(a), ib = spmmrt::read_image(b);
  ASSERT_EQ(ia.pixels.size(), ib.pixels.size());
  for (size_t i = 0; i < ia.pixels.size(); ++i) ASSERT_NEAR(ia.pixels[i], ib.pixels[i], 1e-5f * (1 + ia.pixels[i]));
  std::ifstream f(stats);
  nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["pipeline"], "wavefront");
  for (const char* st : {"wf_generate", "wf_intersect", "wf_shade", "wf_spmm_texel", "wf_spmm_view", "wf_residual",
                         "wf_spmm_sum", "wf_occlusion", "wf_accumulate"})
    EXPECT_TRUE(j["device_ms_per_stage"].contains(st)) << st;
  EXPECT_FALSE(j["device_ms_per_stage"].contains("render_frame"));
  EXPECT_EQ(run("render --pipeline hybrid -o " + kTmp + "/h.png").code, 1);  // CLI11 IsMember
}

TEST_F(Cli, BvhMergeRatioTradesMemoryNotTheImage) {
  // --bvh-merge-ratio: the CPU BVH merges small subtrees into leaves. The hits are the same
  // triangles (the image agrees but for ties on shared edges), the memory per triangle drops
  // (statistics "bvh"), and a negative ratio is a usage error.
  const std::string bunny = std::string(SPMMRT_SHARED_SCENES) + "/stanford-bunny/stanford-bunny.gltf";
  double bpt[2];
  spmmrt::Image img[2];
  const char* ratio[2] = {"0", "2"};
  for (int k = 0; k < 2; ++k) {
    std::string out = kTmp + "/merge" + std::to_string(k) + ".exr", stats = kTmp + "/merge" + std::to_string(k) + ".json";
    Result r = run("render " + bunny + " --spp 2 --res 48x48 --seed 3 --quiet --bvh-merge-ratio " + ratio[k] +
                   " -o " + out + " --stats " + stats);
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream f(stats);
    nlohmann::json j = nlohmann::json::parse(f);
    bpt[k] = j["bvh"]["bytes_per_triangle"].get<double>();
    img[k] = spmmrt::read_image(out);
  }
  EXPECT_LT(bpt[1], 64.0);
  EXPECT_GT(bpt[0], bpt[1] + 4.0);  // 58.4 -> 52.7: the binary leaves already hold up to 4 (blocks of 4)
  ASSERT_EQ(img[0].pixels.size(), img[1].pixels.size());
  double diff = 0, sum = 0;
  for (size_t i = 0; i < img[0].pixels.size(); ++i) {
    diff += std::fabs(double(img[0].pixels[i]) - img[1].pixels[i]);
    sum += std::fabs(double(img[0].pixels[i]));
  }
  EXPECT_LT(diff, 1e-4 * sum);
  EXPECT_EQ(run("render --bvh-merge-ratio -1 -o " + kTmp + "/m.png").code, 1);
}

TEST_F(Cli, ExrOutputIsLinearFloat) {
  std::string out = kTmp + "/cornell.exr";
  Result r = run("render --spp 2 --res 32x32 --quiet -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  spmmrt::Image img = spmmrt::read_image(out);
  double mx = 0;
  for (float v : img.pixels) mx = std::max(mx, double(v));
  EXPECT_GT(mx, 1.0);  // the light itself is brighter than 1: not clamped
}

TEST_F(Cli, UsageErrorsExitWithOne) {
  EXPECT_EQ(run("render --res banana -o " + kTmp + "/x.png").code, 1);
  EXPECT_EQ(run("render --no-such-flag").code, 1);
  EXPECT_EQ(run("").code, 1);
}

TEST_F(Cli, MalformedSceneExitsWithTwoAndNamesTheFile) {
  std::string bad = kTmp + "/broken.gltf";
  write_file(bad, "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [");
  Result r = run("render " + bad + " --spp 1 --res 8x8 --quiet -o " + kTmp + "/y.png");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("broken.gltf"), std::string::npos) << r.output;
  Result missing = run("render " + kTmp + "/does-not-exist.glb --quiet");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.output.find("does-not-exist.glb"), std::string::npos) << missing.output;
}

TEST_F(Cli, NoMatchingDeviceExitsWithThree) {
  Result r = run("render --device no-such-device-xyz --spp 1 --res 8x8 --quiet -o " + kTmp + "/z.png");
  EXPECT_EQ(r.code, 3) << r.output;
}

TEST_F(Cli, TimeLimitWritesTheImageSoFar) {
  std::string out = kTmp + "/limited.png";
  std::remove(out.c_str());
  Result r = run("render --spp 100000 --res 64x64 --time-limit 1 --quiet -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  spmmrt::ImageMetadata meta;
  spmmrt::read_image(out, &meta);
  int spp = std::stoi(*meta.find(spmmrt::kMetaSamples));
  EXPECT_GT(spp, 0);
  EXPECT_LT(spp, 100000);
}

TEST_F(Cli, InterruptWritesTheImageSoFar) {
  std::string out = kTmp + "/interrupted.png";
  std::remove(out.c_str());
  // wait until a progress line shows at least one finished frame, then interrupt
  std::string log = kTmp + "/interrupt.log";
  // The log of an earlier run must go first: the shell's loop below may read the file before the
  // background render has truncated it, find the old progress line and interrupt the render
  // while it is still compiling, before its first frame: a likely cause of the test's rare
  // failures at ~1.5 s in loaded full-suite runs (not reproduced on demand).
  std::remove(log.c_str());
  std::string cmd = "POCL_MAX_PTHREAD_COUNT=2 " + kExe + " render --spp 100000 --res 64x64 -o " + out + " 2> " +
                    log + " & pid=$!; for i in $(seq 1 240); do grep -qE ': [1-9][0-9]*/[0-9]+ spp, ' " + log +
                    " && break; sleep 0.5; done; sleep 1; kill -INT $pid; wait $pid; echo rc=$?";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[256] = {};
  std::string all;
  while (fgets(buf, sizeof(buf), p)) all += buf;
  pclose(p);
  // On failure, show what the render printed.
  std::ifstream lf(log);
  const std::string render_log((std::istreambuf_iterator<char>(lf)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("rc=130"), std::string::npos) << all << "\nrender log:\n" << render_log;
  spmmrt::ImageMetadata meta;
  ASSERT_NO_THROW(spmmrt::read_image(out, &meta)) << render_log;
  ASSERT_NE(meta.find(spmmrt::kMetaSamples), nullptr) << render_log;
  EXPECT_GT(std::stoi(*meta.find(spmmrt::kMetaSamples)), 0) << render_log;
}

TEST_F(Cli, DevicesListsPoCL) {
  Result r = run("devices");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("Portable Computing Language"), std::string::npos) << r.output;
}

TEST_F(Cli, SharedScenesRender) {
  for (const char* rel : {"cornell-box/cornellBox-2.80-Eevee-gltf.gltf", "spot/spot.gltf", "stanford-bunny/stanford-bunny.gltf"}) {
    std::string out = kTmp + "/shared.png";
    Result r = run(std::string("render ") + SPMMRT_SHARED_SCENES + "/" + rel + " --spp 2 --res 48x48 --quiet -o " + out);
    ASSERT_EQ(r.code, 0) << rel << "\n" << r.output;
    spmmrt::Image img = spmmrt::read_image(out);
    double sum = 0;
    for (float v : img.pixels) sum += v;
    EXPECT_GT(sum, 0.0) << rel << " rendered black";
  }
}

TEST_F(Cli, KernelDirLoadsSourcesFromDisk) {
  std::string out = kTmp + "/kdir.png";
  Result r = run(std::string("render --spp 1 --res 16x16 --quiet --kernel-dir ") + SPMMRT_SOURCE_DIR + "/kernels -o " + out);
  EXPECT_EQ(r.code, 0) << r.output;
  Result bad = run("render --spp 1 --res 16x16 --quiet --kernel-dir " + kTmp + "/no-such-dir -o " + out);
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("no-such-dir"), std::string::npos) << bad.output;
}
