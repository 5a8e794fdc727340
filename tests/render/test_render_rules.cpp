// Accumulation rules, reproducibility, the non-finite guard, host-vs-device agreement and
// the kernel variants, on PoCL.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "analytic_scenes.h"
#include "common/pocl_context.h"
#include "cl/device.h"
#include "render/reference.h"
#include "render/renderer.h"

using namespace spmmrt;
using namespace spmmrt::testing;

namespace {

clx::Context& ctx() { return pocl_context(); }

RenderSettings small(int w = 24, int h = 24) {
  RenderSettings rs;
  rs.width = w;
  rs.height = h;
  return rs;
}

double mean(const Image& img) {
  double s = 0;
  for (float v : img.pixels) s += v;
  return s / img.pixels.size();
}

}  // namespace

TEST(RenderRules, EmissionChangeKeepsAccumulationAndScalesLinearly) {
  Renderer r(ctx(), builtin_cornell_box(), small());
  for (int f = 0; f < 4; ++f) r.render_frame();
  Image a = r.resolve();
  ASSERT_GT(r.light_count(), 0u);
  glm::vec3 e = r.light_emission(0);
  r.set_light_emission(0, 2.0f * e);
  r.set_ambient(glm::vec3(0.0f));
  EXPECT_EQ(r.frames(), 4u);  // no reset
  Image b = r.resolve();
  r.set_light_emission(0, glm::vec3(0.0f));
  Image zero = r.resolve();
  for (float v : zero.pixels) ASSERT_EQ(v, 0.0f);  // the light is the only source once ambient is 0
  // b = 2 * (a - ambient part): check through linearity with the ambient part removed
  r.set_light_emission(0, e);
  Image c = r.resolve();  // light only, original emission
  for (size_t i = 0; i < b.pixels.size(); ++i) ASSERT_NEAR(b.pixels[i], 2.0f * c.pixels[i], 1e-5f + 1e-5f * b.pixels[i]);
  double ma = mean(a), mc = mean(c);
  EXPECT_GT(ma, mc);  // a had the ambient term on top
}

TEST(RenderRules, CameraMoveResets) {
  Renderer r(ctx(), builtin_cornell_box(), small());
  for (int f = 0; f < 3; ++f) r.render_frame();
  Camera cam = r.camera();
  cam.eye += glm::vec3(0.01f, 0, 0);
  r.set_camera(cam);
  EXPECT_EQ(r.frames(), 0u);
  r.render_frame();
  EXPECT_EQ(r.frames(), 1u);
}

TEST(RenderRules, SeedMakesRendersReproducible) {
  RenderSettings rs = small();
  rs.seed = 7;
  Renderer a(ctx(), builtin_cornell_box(), rs), b(ctx(), builtin_cornell_box(), rs);
  rs.seed = 8;
  Renderer c(ctx(), builtin_cornell_box(), rs);
  for (int f = 0; f < 3; ++f) a.render_frame(), b.render_frame(), c.render_frame();
  Image ia = a.resolve(), ib = b.resolve(), ic = c.resolve();
  EXPECT_EQ(ia.pixels, ib.pixels);
  EXPECT_NE(ia.pixels, ic.pixels);
}

TEST(RenderRules, NonFiniteSamplesAreDroppedAndCounted) {
  Scene s = feature_scene(true, false, false, false);
  s.materials[0].base_color = glm::vec3(std::nanf(""), 0.5f, 0.5f);  // injected NaN albedo
  RenderSettings rs = small();
  Renderer r(ctx(), s, rs);
  r.context().read_status(true);
  r.render_frame();
  r.render_frame();
  Image img = r.resolve();
  for (float v : img.pixels) ASSERT_TRUE(std::isfinite(v));
  EXPECT_GT(r.stats().nonfinite, 0u);
}

TEST(RenderRules, HostDoubleReferenceAgreesWithDevice) {
  RenderSettings rs = small(32, 32);
  rs.seed = 3;
  const uint32_t frames = 8;
  Renderer r(ctx(), builtin_cornell_box(), rs);
  for (uint32_t f = 0; f < frames; ++f) r.render_frame();
  Image dev = r.resolve();
  Image ref = render_reference(builtin_cornell_box(), rs, frames);
  ASSERT_EQ(dev.pixels.size(), ref.pixels.size());
  // Same counter-based random numbers on both sides: pixels agree to float rounding, except
  // where float and double take a different branch (a ray grazing an edge); bound both.
  size_t close = 0;
  double sum_abs = 0, sum_ref = 0;
  for (size_t i = 0; i < dev.pixels.size(); ++i) {
    double d = std::fabs(double(dev.pixels[i]) - ref.pixels[i]);
    sum_abs += d;
    sum_ref += std::fabs(ref.pixels[i]);
    if (d <= 1e-4 + 1e-3 * std::fabs(ref.pixels[i])) ++close;
  }
  double frac = double(close) / dev.pixels.size();
  std::printf("host double vs PoCL float: %.3f%% of samples within 1e-3 relative, mean |diff| / mean = %.3g\n",
              100 * frac, sum_abs / sum_ref);
  EXPECT_GT(frac, 0.99);
  EXPECT_LT(sum_abs / sum_ref, 2e-3);
}

TEST(RenderRules, EveryKernelVariantCompilesAndRuns) {
  // All 2^5 combinations of the scene features times AO on/off (SPMM variants are covered by
  // the SPMM tests). Each must build on PoCL and render one finite frame.
  int ran = 0;
  for (int mask = 0; mask < 32; ++mask) {
    bool punctual = mask & 1, area = mask & 2, mirror = mask & 4, textured = mask & 8, ao = mask & 16;
    Scene s = feature_scene(punctual, area, mirror, textured);
    RenderSettings rs = small(16, 16);
    rs.ao = ao;
    Renderer r(ctx(), s, rs);
    const Variant& v = r.variant();
    ASSERT_EQ(v.punctual, punctual);
    ASSERT_EQ(v.area, area);
    ASSERT_EQ(v.mirror, mirror);
    ASSERT_EQ(v.textures, textured);
    ASSERT_EQ(v.ao, ao);
    r.render_frame();
    Image img = r.resolve();
    for (float x : img.pixels) ASSERT_TRUE(std::isfinite(x)) << v.key();
    if (punctual || area || ao) {
      EXPECT_GT(mean(img), 0.0) << v.key();
    }
    ++ran;
  }
  EXPECT_EQ(ran, 32);
}

TEST(RenderRules, PrefetchVariantRendersTheSameImageInBothPipelines) {
  // The CPU policy prefetches pushed BVH children for large scenes (prefetch_min_triangles);
  // here the threshold is lowered so that the Cornell box gets that variant. A prefetch changes
  // no result: the images are identical, in the megakernel and the wavefront pipeline.
  clx::DevicePolicy saved = ctx().policy();
  clx::DevicePolicy p = saved;
  p.bvh_layout = "wide8";
  for (const char* pipeline : {"mega", "wavefront"}) {
    RenderSettings rs = small(32, 32);
    rs.seed = 5;
    rs.ao = true;
    rs.pipeline = pipeline;
    p.prefetch_min_triangles = 0;
    ctx().set_policy(p);
    Renderer off(ctx(), builtin_cornell_box(), rs);
    p.prefetch_min_triangles = 1;
    ctx().set_policy(p);
    Renderer on(ctx(), builtin_cornell_box(), rs);
    ctx().set_policy(saved);
    EXPECT_FALSE(off.variant().prefetch_nodes);
    ASSERT_TRUE(on.variant().prefetch_nodes);
    EXPECT_EQ(on.variant().key(), off.variant().key() + ".pf");
    EXPECT_STREQ(on.pipeline_name(), pipeline);
    for (int f = 0; f < 3; ++f) off.render_frame(), on.render_frame();
    Image a = off.resolve(), b = on.resolve();
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    size_t differ = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i) differ += a.pixels[i] != b.pixels[i];
    EXPECT_EQ(differ, 0u) << pipeline;
    EXPECT_GT(mean(b), 0.0);
  }
}

TEST(RenderRules, TraversalLaunchShapesRenderTheSameImage) {
  // The traversal kernels' work-items take trace_items_per_work_item consecutive items (CPU
  // policy 64 in groups of one, GPUs 1 in groups of local_size): the megakernel's pixels, the
  // wavefront pipeline's rays in wf_intersect and wf_occlusion. The shapes differ only in which
  // work-item takes an item: identical images and ray counts, with a frame size that is no
  // multiple of the items per work-item, queues of every length, and megakernel launches split
  // into several slices (max_pixels_per_launch).
  clx::DevicePolicy saved = ctx().policy();
  RenderSettings rs = small(37, 29);
  rs.seed = 3;
  rs.ao = true;
  struct Shape {
    size_t local, items, slice;
  };
  const Shape shapes[] = {{16, 1, 1u << 22}, {1, 64, 1u << 22}, {2, 7, 200}, {4, 3, 1}};
  for (const char* pipeline : {"mega", "wavefront"}) {
    rs.pipeline = pipeline;
    std::vector<Image> images;
    std::vector<uint64_t> rays;  // shadow + AO rays as the kernels counted them
    for (const Shape& sh : shapes) {
      clx::DevicePolicy p = saved;
      p.trace_local_size = sh.local;
      p.trace_items_per_work_item = sh.items;
      p.max_pixels_per_launch = sh.slice;
      ctx().set_policy(p);
      Renderer r(ctx(), builtin_cornell_box(), rs);
      ctx().set_policy(saved);
      EXPECT_EQ(r.variant().items_per_work_item, sh.items);
      EXPECT_STREQ(r.pipeline_name(), pipeline);
      for (int f = 0; f < 2; ++f) r.render_frame(true);
      rays.push_back(r.stats().shadow_rays + r.stats().ao_rays);
      images.push_back(r.resolve());
    }
    EXPECT_GT(mean(images[0]), 0.0);
    for (size_t k = 1; k < images.size(); ++k) {
      ASSERT_EQ(images[k].pixels.size(), images[0].pixels.size());
      size_t differ = 0;
      for (size_t i = 0; i < images[0].pixels.size(); ++i) differ += images[k].pixels[i] != images[0].pixels[i];
      EXPECT_EQ(differ, 0u) << pipeline << " shape " << k;
      EXPECT_EQ(rays[k], rays[0]) << pipeline << " shape " << k;
    }
    EXPECT_GT(rays[0], 0u);
  }
}

TEST(RenderRules, BothBvhLayoutsRenderTheSameImage) {
  // The CPU policy traverses the 8-wide BVH; GPUs get BVH2. Both are compiled and run here.
  clx::DevicePolicy saved = ctx().policy();
  RenderSettings rs = small(32, 32);
  rs.seed = 11;
  clx::DevicePolicy p = saved;
  p.bvh_layout = "bvh2";
  ctx().set_policy(p);
  Renderer a(ctx(), builtin_cornell_box(), rs);
  p.bvh_layout = "wide8";
  ctx().set_policy(p);
  Renderer b(ctx(), builtin_cornell_box(), rs);
  ctx().set_policy(saved);
  EXPECT_FALSE(a.variant().wide_bvh);
  EXPECT_TRUE(b.variant().wide_bvh);
  for (int f = 0; f < 4; ++f) a.render_frame(), b.render_frame();
  Image ia = a.resolve(), ib = b.resolve();
  // Same rays, same watertight test, same closest hits: identical up to ties between
  // coplanar triangles (none in this scene).
  double maxd = 0;
  for (size_t i = 0; i < ia.pixels.size(); ++i) maxd = std::max(maxd, double(std::fabs(ia.pixels[i] - ib.pixels[i])));
  EXPECT_LT(maxd, 1e-5);
}
