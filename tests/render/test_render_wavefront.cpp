// The wavefront pipeline (kernels/render/wavefront.h) against the megakernel, on PoCL: every
// value is computed by the same stage functions in the same order, so the two images must
// agree to float rounding (the compilers may contract differently) on every feature variant,
// on the SPMM variants (residual on/off, N_PCA, buffers/images, hemicube) and with the frame
// split into several tiles; the ray counts of both must agree; every wavefront kernel has a
// Table 3 group. The megakernel itself is checked against closed forms and the host double
// reference elsewhere (test_render_analytic, test_render_rules), so agreement here carries
// those oracles over to the wavefront path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "analytic_scenes.h"
#include "common/pocl_context.h"
#include "render/renderer.h"
#include "render/spmm_binding.h"
#include "render/wavefront_stages.h"

using namespace spmmrt;
using namespace spmmrt::testing;

namespace {

struct Pair {
  Image mega, wave;
  RenderStats smega, swave;
  std::string key;
  double max_rel = 0, mean_rel = 0;
};

Pair render_both(const Scene& scene, RenderSettings rs, const std::vector<spmm::Material>& spmms, int frames) {
  Pair p;
  rs.pipeline = "mega";
  Renderer a(pocl_context(), scene, rs, spmms);
  rs.pipeline = "wavefront";
  Renderer b(pocl_context(), scene, rs, spmms);
  EXPECT_FALSE(a.wavefront());
  EXPECT_TRUE(b.wavefront());
  for (int f = 0; f < frames; ++f) a.render_frame(true), b.render_frame(true);
  p.mega = a.resolve();
  p.wave = b.resolve();
  p.smega = a.stats();
  p.swave = b.stats();
  p.key = a.variant().key();
  double sum_d = 0, sum_a = 0;
  for (size_t i = 0; i < p.mega.pixels.size(); ++i) {
    double x = p.mega.pixels[i], y = p.wave.pixels[i];
    double d = std::fabs(x - y);
    sum_d += d;
    sum_a += std::fabs(x);
    p.max_rel = std::max(p.max_rel, d / (std::fabs(x) + 1e-4));
  }
  p.mean_rel = sum_a > 0 ? sum_d / sum_a : sum_d;
  return p;
}

// Same image to float rounding: contraction differences are ~1e-7 relative per operation; a
// pixel is a sum of a few dozen of them.
void expect_same(const Pair& p) {
  ASSERT_EQ(p.mega.pixels.size(), p.wave.pixels.size());
  for (float v : p.wave.pixels) ASSERT_TRUE(std::isfinite(v)) << p.key;
  EXPECT_LT(p.max_rel, 1e-4) << p.key;
  EXPECT_LT(p.mean_rel, 1e-5) << p.key;
  EXPECT_EQ(p.swave.primary_rays, p.smega.primary_rays) << p.key;
  EXPECT_EQ(p.swave.shadow_rays, p.smega.shadow_rays) << p.key;
  EXPECT_EQ(p.swave.specular_rays, p.smega.specular_rays) << p.key;
  // The megakernel traces an AO ray before it knows f; the wavefront skips it when f is 0
  // (view below the shading horizon), which adds nothing either way.
  EXPECT_LE(p.swave.ao_rays, p.smega.ao_rays) << p.key;
  EXPECT_GE(double(p.swave.ao_rays), 0.98 * double(p.smega.ao_rays)) << p.key;
  EXPECT_EQ(p.swave.nonfinite, 0u) << p.key;
}

RenderSettings small(int w, int h, uint32_t seed) {
  RenderSettings rs;
  rs.width = w;
  rs.height = h;
  rs.seed = seed;
  return rs;
}

}  // namespace

TEST(RenderWavefront, MatchesMegakernelOnEveryFeatureVariant) {
  for (int mask = 0; mask < 32; ++mask) {
    bool punctual = mask & 1, area = mask & 2, mirror = mask & 4, textured = mask & 8, ao = mask & 16;
    RenderSettings rs = small(20, 20, 5);
    rs.ao = ao;
    Pair p = render_both(feature_scene(punctual, area, mirror, textured), rs, {}, 3);
    expect_same(p);
    if (punctual || area || ao) {
      double m = 0;
      for (float v : p.wave.pixels) m += v;
      EXPECT_GT(m, 0.0) << p.key;
    }
  }
}

TEST(RenderWavefront, MatchesMegakernelOnTheSpmmVariants) {
  struct Case {
    const char* name;
    bool residual;
    int npca, images;
    bool hemicube;
  };
  const Case cases[] = {{"residual, all PCA terms", true, -1, 0, false}, {"no residual", false, -1, 0, false},
                        {"N_PCA 0", true, 0, 0, false},                   {"N_PCA 2", true, 2, 0, false},
                        {"hemicube", true, -1, 0, true},                  {"images", true, -1, 1, false}};
  for (const Case& c : cases) {
    if (c.images && !pocl_context().info().image_support) {
      std::printf("skipping the image case: the device has no image support\n");
      continue;
    }
    Scene scene = builtin_cornell_box();
    std::vector<spmm::Material> spmms = bind_builtin_spmm(scene);
    RenderSettings rs = small(40, 40, 9);
    rs.residual = c.residual;
    rs.npca = c.npca;
    rs.spmm_images = c.images;
    rs.spmm_hemicube = c.hemicube;
    Pair p = render_both(scene, rs, spmms, 3);
    std::printf("%-24s %s: max rel %.2e, mean rel %.2e\n", c.name, p.key.c_str(), p.max_rel, p.mean_rel);
    expect_same(p);
  }
}

TEST(RenderWavefront, MatchesMegakernelWithTheGpuBvhLayout) {
  // GPUs get BVH2 nodes (device policy); the wavefront kernels are built for that layout too.
  clx::DevicePolicy saved = pocl_context().policy();
  clx::DevicePolicy p = saved;
  p.bvh_layout = "bvh2";
  pocl_context().set_policy(p);
  Scene scene = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(scene);
  Pair pr = render_both(scene, small(32, 32, 4), spmms, 2);
  pocl_context().set_policy(saved);
  EXPECT_NE(pr.key.find(".b2."), std::string::npos) << pr.key;
  expect_same(pr);
}

TEST(RenderWavefront, TiledFramesAndManyLightsMatch) {
  // 16 point lights + AO = 17 queries per shading point, and a frame split into 7 tiles.
  Scene s = feature_scene(true, true, true, false);
  for (int k = 0; k < 15; ++k) {
    PunctualLight pl;
    pl.position = glm::vec3(-1.5f + 0.2f * k, 1.2f + 0.05f * k, 0.3f);
    pl.intensity = 0.4f;
    s.lights.push_back(pl);
  }
  RenderSettings rs = small(30, 30, 2);
  rs.wavefront_tile = 128;
  Pair p = render_both(s, rs, {}, 2);
  expect_same(p);
}

TEST(RenderWavefront, EveryStageIsTimedAndGroupedAsTable3) {
  Scene scene = builtin_cornell_box();
  std::vector<spmm::Material> spmms = bind_builtin_spmm(scene);
  RenderSettings rs = small(32, 32, 1);
  rs.pipeline = "wavefront";
  pocl_context().reset_stage_times();
  Renderer r(pocl_context(), scene, rs, spmms);
  r.render_frame();
  pocl_context().finish();
  int groups[3] = {0, 0, 0};
  for (const auto& st : pocl_context().stage_times()) {
    if (st.name.rfind("wf_", 0) != 0) continue;
    std::string g = wavefront_stage_group(st.name);
    ASSERT_FALSE(g.empty()) << st.name;
    EXPECT_GT(st.launches, 0u) << st.name;
    EXPECT_GE(st.total_ms, 0.0) << st.name;
    groups[g == "ray tracing" ? 0 : g == "basis" ? 1 : 2]++;
  }
  // generate, intersect, shade, occlusion, accumulate; texel, expand, >= 1 basis model, sum;
  // view and residual
  EXPECT_EQ(groups[0], 5);
  EXPECT_GE(groups[1], 4);
  EXPECT_EQ(groups[2], 2);
  EXPECT_EQ(std::string(wavefront_stage_group("render_frame")), "");
}

TEST(RenderWavefront, RejectsAnUnknownPipeline) {
  RenderSettings rs = small(8, 8, 0);
  rs.pipeline = "hybrid";
  EXPECT_THROW(Renderer(pocl_context(), builtin_cornell_box(), rs), InputError);
}
