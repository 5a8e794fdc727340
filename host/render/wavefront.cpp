// Wavefront pipeline host side: builds kernels/render/wavefront.cl for the scene's variant,
// sizes the queues, and drives one frame as a sequence of stage launches per bounce depth
// (kernels/render/wavefront.h documents the stages). Every launch goes through
// clx::Context::enqueue under the stage's kernel name, so the statistics and `spmmrt report`
// get exact per-stage device times from the profiling events.
#include <algorithm>
#include <array>

#include "render/launch_util.h"
#include "render/renderer.h"
#include "render/wavefront.h"
#include "render/wavefront_stages.h"

// Host sizes must match the device records (float4/uint4 members only, so no padding games).
static_assert(sizeof(WfPath) == 64, "WfPath layout");
static_assert(sizeof(WfShade) == 48, "WfShade layout");
static_assert(sizeof(WfQuery) == 80, "WfQuery layout");
static_assert(sizeof(WfSpmmRec) == 96, "WfSpmmRec layout");

namespace spmmrt {

namespace {

// Queue memory budget per pass; a frame is split into pixel tiles that fit it.
constexpr size_t kWavefrontBudgetBytes = size_t(192) << 20;

}  // namespace

const char* wavefront_stage_group(const std::string& stage) {
  if (stage == "wf_spmm_texel" || stage == "wf_spmm_expand" || stage == "wf_spmm_sum" ||
      stage.rfind("wf_basis_", 0) == 0)
    return "basis";
  if (stage == "wf_spmm_view" || stage == "wf_residual") return "residual";
  if (stage.rfind("wf_", 0) == 0) return "ray tracing";
  return "";
}

void Renderer::wf_build_program() {
  clx::Context::BuildReport rep;
  std::vector<std::string> defs = variant_.defines();
  // queries per shading point: one per light, one AO ray
  defs.push_back("-DWF_QMAX=" + std::to_string(std::max<size_t>(1, lights_.size() + (settings_.ao ? 1 : 0))));
  wf_.program = ctx_.build("render/wavefront.cl", defs, &rep);
  stats_.compile_ms += rep.ms;
  stats_.compile_cached = stats_.compile_cached && rep.cached;
  wf_.k.clear();
  std::vector<std::string> names = {"wf_generate", "wf_intersect", "wf_shade", "wf_occlusion", "wf_accumulate"};
  wf_.models.clear();
  if (variant_.spmm) {
    for (const char* n : {"wf_spmm_texel", "wf_spmm_expand", "wf_spmm_sum"}) names.push_back(n);
    if (variant_.residual) {
      names.push_back("wf_spmm_view");
      names.push_back("wf_residual");
    }
    for (uint32_t m = 0; m < 7; ++m)
      if (variant_.brdf_models & (1u << m)) {
        wf_.models.push_back(m);
        names.push_back("wf_basis_" + std::to_string(m));
      }
  }
  for (const std::string& n : names) wf_.k[n] = ctx_.kernel(wf_.program, n);
}

void Renderer::wf_alloc() {
  uint32_t qpp = uint32_t(lights_.size()) + (settings_.ao ? 1u : 0u);  // queries per shading point
  wf_.maxf = 1;
  for (const DevSpmmDesc& d : packed_.descs) wf_.maxf = std::max(wf_.maxf, d.max_functions);
  size_t segs = 0;  // one pair queue per compiled-in basis model (wf_build_program's kernels)
  for (uint32_t m = 0; m < 7; ++m) segs += (variant_.brdf_models >> m) & 1u;
  size_t per_query = sizeof(WfQuery) + (variant_.spmm ? sizeof(uint32_t) + wf_.maxf * (sizeof(float4) + segs * 4) : 0);
  size_t per_pixel = 2 * sizeof(WfPath) + sizeof(float4) + sizeof(WfShade) + qpp * per_query +
                     (variant_.spmm ? sizeof(WfSpmmRec) + sizeof(uint32_t) : 0);
  size_t local = ctx_.policy().local_size;
  size_t tile = std::max<size_t>(local, kWavefrontBudgetBytes / per_pixel / local * local);
  if (settings_.wavefront_tile > 0) tile = round_up(size_t(settings_.wavefront_tile), local);
  wf_.tile = uint32_t(std::min<size_t>(tile, num_pixels_));
  wf_.query_cap = std::max<uint32_t>(1, wf_.tile * std::max<uint32_t>(qpp, 1));
  wf_.pair_cap = wf_.query_cap * wf_.maxf;
  size_t t = wf_.tile;
  wf_.paths[0] = ctx_.alloc("wf_paths_a", t * sizeof(WfPath));
  wf_.paths[1] = ctx_.alloc("wf_paths_b", t * sizeof(WfPath));
  wf_.hits = ctx_.alloc("wf_hits", t * sizeof(float4));
  wf_.shades = ctx_.alloc("wf_shades", t * sizeof(WfShade));
  wf_.queries = ctx_.alloc("wf_queries", size_t(wf_.query_cap) * sizeof(WfQuery));
  wf_.counters = ctx_.alloc("wf_counters", WFC_WORDS * sizeof(uint32_t));
  // SPMM queues only when the scene has SPMM materials (0-byte placeholders otherwise)
  bool sp = variant_.spmm;
  wf_.spmm_shades = ctx_.alloc("wf_spmm_shades", sp ? t * sizeof(uint32_t) : 0);
  wf_.spmm_queries = ctx_.alloc("wf_spmm_queries", sp ? size_t(wf_.query_cap) * sizeof(uint32_t) : 0);
  wf_.recs = ctx_.alloc("wf_spmm_records", sp ? t * sizeof(WfSpmmRec) : 0);
  wf_.pairs = ctx_.alloc("wf_pairs", sp ? segs * size_t(wf_.pair_cap) * sizeof(uint32_t) : 0);
  wf_.terms = ctx_.alloc("wf_terms", sp ? size_t(wf_.pair_cap) * sizeof(float4) : 0);
}

void Renderer::wf_render_frame(bool count_rays) {
  double t0 = now_ms();
  DevFrame fr = frame_params();
  const size_t local = ctx_.policy().local_size;
  cl::CommandQueue& q = ctx_.queue();
  auto launch = [&](const std::string& name, uint32_t n) {
    if (n) ctx_.enqueue(name, wf_.k.at(name), cl::NDRange(round_up(n, local)), cl::NDRange(local));
  };
  // The two trace stages: the traversal kernels' launch shape (variant_.items_per_work_item
  // queue entries per work-item, work-groups of render_local_), as render_frame's.
  auto launch_trace = [&](const std::string& name, uint32_t n) {
    if (n)
      ctx_.enqueue(name, wf_.k.at(name),
                   cl::NDRange(clx::Context::items_global_size(n, variant_.items_per_work_item, render_local_)),
                   cl::NDRange(render_local_));
  };
  // (blocking writes of zeros: PoCL 3.1 aborts on clEnqueueFillBuffer between profiled kernels)
  const std::array<uint32_t, WFC_WORDS> zeros{};
  q.enqueueWriteBuffer(wf_.counters, CL_TRUE, 0, WFC_WORDS * sizeof(uint32_t), zeros.data());

  cl::Kernel& kg = wf_.k.at("wf_generate");
  cl::Kernel& ki = wf_.k.at("wf_intersect");
  cl::Kernel& ks = wf_.k.at("wf_shade");
  cl::Kernel& ko = wf_.k.at("wf_occlusion");
  cl::Kernel& ka = wf_.k.at("wf_accumulate");
  const int si = set_scene_args(ki), ss = set_scene_args(ks), so = set_scene_args(ko);
  const bool residual = variant_.spmm && variant_.residual;

  for (uint32_t first = 0; first < num_pixels_; first += wf_.tile) {
    uint32_t n = std::min(wf_.tile, num_pixels_ - first);
    fr.pixel_offset = first;
    kg.setArg(0, sizeof(DevCamera), &dev_camera_);
    kg.setArg(1, sizeof(DevFrame), &fr);
    kg.setArg(2, n);
    kg.setArg(3, wf_.paths[0]);
    launch("wf_generate", n);
    int cur = 0;
    uint32_t count = n;
    for (uint32_t depth = 0; depth <= fr.max_depth && count > 0; ++depth) {
      ki.setArg(si + 0, count);
      ki.setArg(si + 1, wf_.paths[cur]);
      ki.setArg(si + 2, wf_.hits);
      ki.setArg(si + 3, ctx_.status_buffer());
      launch_trace("wf_intersect", count);

      // per-depth queue counters (words 0..4 and the pair counters); the frame's ray counts
      // (words 5..7) keep accumulating
      q.enqueueWriteBuffer(wf_.counters, CL_TRUE, 0, WFC_SPEC * sizeof(uint32_t), zeros.data());
      q.enqueueWriteBuffer(wf_.counters, CL_TRUE, WFC_PAIRS * sizeof(uint32_t),
                           (WFC_WORDS - WFC_PAIRS) * sizeof(uint32_t), zeros.data());
      int a = ss;
      ks.setArg(a++, sizeof(DevFrame), &fr);
      ks.setArg(a++, depth);
      ks.setArg(a++, count);
      ks.setArg(a++, wf_.paths[cur]);
      ks.setArg(a++, wf_.hits);
      ks.setArg(a++, wf_.paths[1 - cur]);
      ks.setArg(a++, wf_.shades);
      ks.setArg(a++, wf_.queries);
      ks.setArg(a++, wf_.spmm_shades);
      ks.setArg(a++, wf_.spmm_queries);
      ks.setArg(a++, wf_.counters);
      ks.setArg(a++, sum_);
      ks.setArg(a++, comp_);
      ks.setArg(a++, ctx_.status_buffer());
      launch("wf_shade", count);
      std::array<uint32_t, WFC_WORDS> c{};
      q.enqueueReadBuffer(wf_.counters, CL_TRUE, 0, WFC_WORDS * sizeof(uint32_t), c.data());
      const uint32_t nq = c[WFC_QUERIES], nsh = c[WFC_SPMM_SHADE], nsq = c[WFC_SPMM_QUERY];

      if (variant_.spmm && nsq > 0) {
        cl::Kernel& kt = wf_.k.at("wf_spmm_texel");
        a = 0;
        kt.setArg(a++, spmm_desc_buf_);
        kt.setArg(a++, nsh);
        kt.setArg(a++, wf_.shades);
        kt.setArg(a++, wf_.spmm_shades);
        kt.setArg(a++, wf_.recs);
        set_spmm_table_args(kt, a);
        launch("wf_spmm_texel", nsh);
        if (residual) {
          cl::Kernel& kv = wf_.k.at("wf_spmm_view");
          a = 0;
          kv.setArg(a++, spmm_desc_buf_);
          kv.setArg(a++, sizeof(DevFrame), &fr);
          kv.setArg(a++, nsh);
          kv.setArg(a++, wf_.recs);
          set_spmm_table_args(kv, a);
          launch("wf_spmm_view", nsh);
        }
        cl::Kernel& ke = wf_.k.at("wf_spmm_expand");
        a = 0;
        ke.setArg(a++, spmm_desc_buf_);
        ke.setArg(a++, nsq);
        ke.setArg(a++, wf_.queries);
        ke.setArg(a++, wf_.spmm_queries);
        ke.setArg(a++, wf_.shades);
        ke.setArg(a++, wf_.recs);
        ke.setArg(a++, wf_.maxf);
        ke.setArg(a++, wf_.pair_cap);
        ke.setArg(a++, wf_.pairs);
        ke.setArg(a++, wf_.counters);
        ke.setArg(a++, wf_.terms);
        set_spmm_table_args(ke, a);
        launch("wf_spmm_expand", nsq);
        q.enqueueReadBuffer(wf_.counters, CL_TRUE, 0, WFC_WORDS * sizeof(uint32_t), c.data());
        for (size_t seg = 0; seg < wf_.models.size(); ++seg) {
          uint32_t m = wf_.models[seg];
          uint32_t np = c[WFC_PAIRS + m];
          if (np == 0) continue;
          std::string name = "wf_basis_" + std::to_string(m);
          cl::Kernel& kb = wf_.k.at(name);
          a = 0;
          kb.setArg(a++, spmm_desc_buf_);
          kb.setArg(a++, np);
          kb.setArg(a++, wf_.queries);
          kb.setArg(a++, wf_.spmm_queries);
          kb.setArg(a++, wf_.shades);
          kb.setArg(a++, wf_.recs);
          kb.setArg(a++, wf_.pairs);
          kb.setArg(a++, uint32_t(seg * wf_.pair_cap));
          kb.setArg(a++, wf_.maxf);
          kb.setArg(a++, wf_.terms);
          set_spmm_table_args(kb, a);
          launch(name, np);
        }
        if (residual) {
          cl::Kernel& kr = wf_.k.at("wf_residual");
          a = 0;
          kr.setArg(a++, spmm_desc_buf_);
          kr.setArg(a++, sizeof(DevFrame), &fr);
          kr.setArg(a++, nsq);
          kr.setArg(a++, wf_.queries);
          kr.setArg(a++, wf_.spmm_queries);
          kr.setArg(a++, wf_.shades);
          kr.setArg(a++, wf_.recs);
          set_spmm_table_args(kr, a);
          launch("wf_residual", nsq);
        }
        cl::Kernel& ku = wf_.k.at("wf_spmm_sum");
        a = 0;
        ku.setArg(a++, spmm_desc_buf_);
        ku.setArg(a++, sizeof(DevFrame), &fr);
        ku.setArg(a++, nsq);
        ku.setArg(a++, wf_.queries);
        ku.setArg(a++, wf_.spmm_queries);
        ku.setArg(a++, wf_.shades);
        ku.setArg(a++, wf_.recs);
        ku.setArg(a++, wf_.terms);
        ku.setArg(a++, wf_.maxf);
        launch("wf_spmm_sum", nsq);
      }

      ko.setArg(so + 0, nq);
      ko.setArg(so + 1, wf_.queries);
      ko.setArg(so + 2, wf_.counters);
      ko.setArg(so + 3, ctx_.status_buffer());
      launch_trace("wf_occlusion", nq);
      ka.setArg(0, sizeof(DevFrame), &fr);
      ka.setArg(1, nq);
      ka.setArg(2, wf_.queries);
      ka.setArg(3, wf_.shades);
      ka.setArg(4, sum_);
      ka.setArg(5, comp_);
      ka.setArg(6, ctx_.status_buffer());
      launch("wf_accumulate", nq);
      cur = 1 - cur;
      count = c[WFC_PATHS];
    }
  }
  ctx_.finish();
  ++frame_;
  ++stats_.frames;
  stats_.primary_rays += num_pixels_;
  if (count_rays) {
    std::array<uint32_t, WFC_WORDS> c{};
    q.enqueueReadBuffer(wf_.counters, CL_TRUE, 0, WFC_WORDS * sizeof(uint32_t), c.data());
    stats_.shadow_rays += c[WFC_SHADOW_RAYS];
    stats_.ao_rays += c[WFC_AO_RAYS];
    stats_.specular_rays += c[WFC_SPEC];
  }
  stats_.frame_ms.push_back(now_ms() - t0);
  auto st = ctx_.read_status(false);
  stats_.nonfinite = st[STATUS_NONFINITE];
}

}  // namespace spmmrt
