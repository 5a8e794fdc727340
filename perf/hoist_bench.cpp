// Hoisting benchmark (issue 5; docs/perf/HOIST-AND-SLOTS.md): what computing the
// light-independent SPMM work (texel, cluster/function ids, PCA coefficients, view-slot weights:
// kernels/render/pipeline.h ShadeCtx / stage_material_setup) once per shading point, instead of
// once per light, buys. The paper proposes it (section 5.3: "rendering times increase linearly
// with the number of light sources ... due to the entire evaluation of the data flow").
//
// Scenes: the scalability study's point-light series (host/bench/scenes.h cornell_point_lights:
// SPMM Cornell box, ceiling area light removed, k point lights, total intensity fixed) and its
// all-Lambertian twin (host/report/scenes.h lambertian_twin: same geometry, lights and camera,
// so the same rays; no SPMM), so that SPMM ms = total ms - Lambertian ms.
// Per light count three renderers (hoisted, not hoisted = RenderSettings::spmm_hoist false,
// Lambertian); all of them (every light count) render frames round-robin in one process (odd
// rounds in reverse order) so that the load of the shared machine hits every point alike;
// figure = median ms/frame after one warm-up frame.
// The hoisted and the non-hoisted images are resolved after the same frames with the same seed
// and compared (they compute the same thing, so they should agree to float rounding).
//   hoist_bench [--res WxH] [--frames N] [--lights 1,2,4,8,16] [--json FILE] [--device D]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/scenes.h"
#include "cl/device.h"
#include "render/renderer.h"
#include "report/scenes.h"

using namespace spmmrt;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Ordinary least squares y = a + b x; returns b (the slope).
double ls_slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = double(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  const double den = n * sxx - sx * sx;
  return den != 0 ? (n * sxy - sx * sy) / den : 0.0;
}

std::string loadavg() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

double max_abs_diff(const Image& a, const Image& b) {
  if (a.pixels.size() != b.pixels.size()) return INFINITY;
  double m = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) m = std::max(m, double(std::fabs(a.pixels[i] - b.pixels[i])));
  return m;
}

double max_abs(const Image& a) {
  double m = 0;
  for (float v : a.pixels) m = std::max(m, double(std::fabs(v)));
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hoist_bench: SPMM light-independent work hoisted out of the light loop vs not"};
  std::string res = "512x512", json_file, device, lights_arg = "1,2,4,8,16";
  int frames = 10;
  app.add_option("--res", res, "resolution WxH")->capture_default_str();
  app.add_option("--frames", frames, "timed frames per variant (after 1 warm-up)")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--lights", lights_arg, "point light counts, comma separated (1..16)")->capture_default_str();
  app.add_option("--json", json_file, "write the figures as JSON");
  app.add_option("--device", device, "OpenCL device selector");
  CLI11_PARSE(app, argc, argv);
  int w = 0, h = 0;
  if (std::sscanf(res.c_str(), "%dx%d", &w, &h) != 2 || w < 1 || h < 1) {
    std::cerr << "hoist_bench: --res must be WxH, got \"" << res << "\"\n";
    return 1;
  }
  std::vector<int> counts;
  {
    std::stringstream ss(lights_arg);
    std::string t;
    while (std::getline(ss, t, ',')) {
      const int k = std::atoi(t.c_str());
      if (k < 1 || k > 16) {
        std::cerr << "hoist_bench: --lights: " << t << " not in 1..16\n";
        return 1;
      }
      counts.push_back(k);
    }
    std::sort(counts.begin(), counts.end());
    counts.erase(std::unique(counts.begin(), counts.end()), counts.end());
    if (counts.empty()) {
      std::cerr << "hoist_bench: --lights: no light count\n";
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
    out["loadavg_start"] = loadavg();
    std::vector<double> xs, ms_h, ms_u, ms_l, sp_h, sp_u;
    std::cerr << "hoist_bench: " << ctx->info().name << ", " << w << "x" << h << ", " << frames
              << " frames, load " << loadavg() << "\n";
    // All renderers first, then round-robin frames over every (light count, variant): machine
    // load drift then hits every point alike, so the slopes across light counts are protected
    // too, not only the ratios at one count. Odd rounds run in reverse order.
    struct Point {
      int k;
      std::unique_ptr<Renderer> r[3];  // hoisted, not hoisted, Lambertian
      std::vector<double> t[3];
    };
    std::vector<Point> pts;
    for (int k : counts) {
      bench::BenchScene bs = bench::cornell_point_lights(k);
      report::ReportScene rs{bs.scene, bs.spmms, "lights-" + std::to_string(k)};
      report::ReportScene lam = report::lambertian_twin(rs);
      RenderSettings st;
      st.width = w;
      st.height = h;
      st.pipeline = "mega";  // SPMM_HOIST is a switch of the megakernel's render_pixel (pipeline.h)
      RenderSettings st_u = st;
      st_u.spmm_hoist = false;
      Point p;
      p.k = k;
      p.r[0] = std::make_unique<Renderer>(*ctx, bs.scene, st, bs.spmms);
      p.r[1] = std::make_unique<Renderer>(*ctx, bs.scene, st_u, bs.spmms);
      p.r[2] = std::make_unique<Renderer>(*ctx, lam.scene, st, std::vector<spmm::Material>{});
      for (auto& r : p.r) {
        r->render_frame(false);  // warm-up: first launch of this shape
        r->reset();
      }
      pts.push_back(std::move(p));
    }
    std::vector<std::pair<size_t, int>> order;
    for (size_t i = 0; i < pts.size(); ++i)
      for (int j = 0; j < 3; ++j) order.push_back({i, j});
    for (int f = 0; f < frames; ++f) {
      for (size_t o = 0; o < order.size(); ++o) {
        const auto [i, j] = order[f % 2 == 0 ? o : order.size() - 1 - o];
        pts[i].r[j]->render_frame(false);
        pts[i].t[j].push_back(pts[i].r[j]->stats().frame_ms.back());
      }
    }
    for (Point& p : pts) {
      const int k = p.k;
      Renderer &rh = *p.r[0], &ru = *p.r[1], &rl = *p.r[2];
      const std::vector<double>* t = p.t;
      const Image ih = rh.resolve(), iu = ru.resolve();
      const double diff = max_abs_diff(ih, iu), peak = max_abs(ih);
      const double mh = median(t[0]), mu = median(t[1]), ml = median(t[2]);
      xs.push_back(k);
      ms_h.push_back(mh);
      ms_u.push_back(mu);
      ms_l.push_back(ml);
      sp_h.push_back(mh - ml);
      sp_u.push_back(mu - ml);
      nlohmann::json row;
      row["lights"] = k;
      row["variant_hoisted"] = rh.variant().key();
      row["variant_not_hoisted"] = ru.variant().key();
      row["variant_lambert"] = rl.variant().key();
      row["pipeline"] = rh.pipeline_name();
      row["ms_hoisted"] = mh;
      row["ms_not_hoisted"] = mu;
      row["ms_lambert"] = ml;
      row["ratio_not_hoisted_over_hoisted"] = mu / mh;
      row["spmm_ms_hoisted"] = mh - ml;
      row["spmm_ms_not_hoisted"] = mu - ml;
      row["frame_ms_hoisted"] = t[0];
      row["frame_ms_not_hoisted"] = t[1];
      row["frame_ms_lambert"] = t[2];
      row["image_max_abs_diff"] = diff;
      row["image_max_abs"] = peak;
      out["points"].push_back(row);
      std::cerr << "  lights " << k << ": hoisted " << mh << " ms, not hoisted " << mu << " ms, Lambertian " << ml
                << " ms, image max |diff| " << diff << " (peak " << peak << ")\n";
    }
    const double slope_h = ls_slope(xs, ms_h), slope_u = ls_slope(xs, ms_u), slope_l = ls_slope(xs, ms_l);
    const double sslope_h = ls_slope(xs, sp_h), sslope_u = ls_slope(xs, sp_u);
    out["slope_ms_per_light"] = {{"hoisted", slope_h}, {"not_hoisted", slope_u}, {"lambert", slope_l},
                                 {"spmm_hoisted", sslope_h}, {"spmm_not_hoisted", sslope_u}};
    // Sublinearity: SPMM cost at the largest count / (count x SPMM cost at the smallest), i.e.
    // 1 when every light repeats all of the SPMM work (defined for counts 1 and 16 by the task).
    double sub_h = NAN, sub_u = NAN;
    if (xs.size() >= 2 && xs.front() == 1) {
      const double n = xs.back();
      sub_h = sp_h.back() / (n * sp_h.front());
      sub_u = sp_u.back() / (n * sp_u.front());
    }
    out["sublinearity"] = {{"definition", "SPMM ms at the largest light count / (count x SPMM ms at 1 light)"},
                           {"hoisted", sub_h}, {"not_hoisted", sub_u}};
    out["loadavg_end"] = loadavg();

    // Markdown table.
    std::printf("\n%s, %dx%d, median of %d frames (after 1 warm-up), load %s -> %s\n\n", ctx->info().name.c_str(), w,
                h, frames, out["loadavg_start"].get<std::string>().c_str(), loadavg().c_str());
    std::printf("| lights | hoisted ms | not hoisted ms | not/hoisted | Lambertian ms | SPMM ms hoisted | SPMM ms not hoisted | image max abs diff |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
    for (size_t i = 0; i < xs.size(); ++i)
      std::printf("| %d | %.1f | %.1f | %.3f | %.1f | %.1f | %.1f | %.3g |\n", int(xs[i]), ms_h[i], ms_u[i],
                  ms_u[i] / ms_h[i], ms_l[i], sp_h[i], sp_u[i], out["points"][i]["image_max_abs_diff"].get<double>());
    std::printf("\nleast-squares slope (ms per extra light): hoisted %.2f, not hoisted %.2f, Lambertian %.2f; "
                "SPMM part: hoisted %.2f, not hoisted %.2f\n",
                slope_h, slope_u, slope_l, sslope_h, sslope_u);
    std::printf("sublinearity SPMM(%d) / (%d x SPMM(1)): hoisted %.3f, not hoisted %.3f\n", int(xs.back()),
                int(xs.back()), sub_h, sub_u);
    if (!json_file.empty()) {
      std::ofstream f(json_file);
      if (!f) throw std::runtime_error("cannot write " + json_file);
      f << out.dump(2) << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "hoist_bench: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
