#include "report/report.h"

#include <sys/stat.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <memory>
#include <ostream>
#include <set>
#include <sstream>

#include "cl/device.h"
#include "image/metrics.h"
#include "render/renderer.h"
#include "render/wavefront_stages.h"
#include "report/scenes.h"

#ifndef SPMMRT_REPORT_PLOT_SCRIPT
#define SPMMRT_REPORT_PLOT_SCRIPT ""
#endif

namespace spmmrt::report {

namespace {

int parse_int(const std::string& s, const std::string& tok) {
  char* end = nullptr;
  long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || !end || *end != '\0' || v < 0 || v > 1000000)
    throw InputError("--settings '" + tok + "': '" + s + "' is not a non-negative integer");
  return int(v);
}

// "A..B" or "K"; returns [a, b].
std::pair<int, int> parse_range(const std::string& s, const std::string& tok) {
  size_t dd = s.find("..");
  if (dd == std::string::npos) {
    int k = parse_int(s, tok);
    return {k, k};
  }
  int a = parse_int(s.substr(0, dd), tok), b = parse_int(s.substr(dd + 2), tok);
  if (a > b) throw InputError("--settings '" + tok + "': empty range");
  return {a, b};
}

std::string fmt(double v, int prec = 4) {
  if (!std::isfinite(v)) return v > 0 ? "inf" : (v < 0 ? "-inf" : "nan");
  std::ostringstream s;
  s << std::fixed << std::setprecision(prec) << v;
  return s.str();
}

std::string gfmt(double v, int prec = 6) {
  std::ostringstream s;
  s << std::setprecision(prec) << v;
  return s.str();
}

std::string file_label(const std::string& label) {
  std::string f;
  for (char c : label) f += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '-';
  return f;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void mkdirs(const std::string& path) {
  std::string cur;
  std::istringstream in(path);
  std::string part;
  if (!path.empty() && path[0] == '/') cur = "/";
  while (std::getline(in, part, '/')) {
    if (part.empty()) continue;
    cur += part + "/";
    ::mkdir(cur.c_str(), 0755);
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw InputError("--outdir '" + path + "': cannot create the directory");
}

Image srgb8(const Image& a) {
  Image o = a;
  for (float& v : o.pixels) v = float(srgb_encode_u8(v));
  return o;
}

// Convergence mask: pixels whose reference exceeds 1 in some channel (an emitter seen directly)
// and their 8 neighbours. Their per-sample variance is that of the pixel footprint's coverage of
// a radiance-17 emitter (antialiasing), which swamps the light and AO estimators' own error at
// low resolutions; they are left out of the convergence RMSE (docs/ERROR-VS-TIME.md).
std::vector<uint8_t> emitter_mask(const Image& ref) {
  std::vector<uint8_t> bright(size_t(ref.width) * size_t(ref.height), 0), mask(bright.size(), 0);
  for (int y = 0; y < ref.height; ++y)
    for (int x = 0; x < ref.width; ++x)
      for (int c = 0; c < std::min(ref.channels, 3); ++c)
        if (ref.at(x, y, c) > 1.0f) bright[size_t(y) * size_t(ref.width) + size_t(x)] = 1;
  for (int y = 0; y < ref.height; ++y)
    for (int x = 0; x < ref.width; ++x)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int xx = x + dx, yy = y + dy;
          if (xx >= 0 && yy >= 0 && xx < ref.width && yy < ref.height && bright[size_t(yy) * size_t(ref.width) + size_t(xx)])
            mask[size_t(y) * size_t(ref.width) + size_t(x)] = 1;
        }
  return mask;
}

// RMSE over the unmasked pixels: masked pixels of `a` take b's values (zero difference) and the
// mean is renormalized to the unmasked count.
double rmse_unmasked(Image a, const Image& b, const std::vector<uint8_t>& mask) {
  size_t kept = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i]) {
      ++kept;
      continue;
    }
    for (int c = 0; c < a.channels; ++c) a.pixels[i * size_t(a.channels) + size_t(c)] = b.pixels[i * size_t(b.channels) + size_t(c)];
  }
  if (kept == 0) return 0;
  return rmse(a, b) * std::sqrt(double(mask.size()) / double(kept));
}

void parse_res(const std::string& s, int* w, int* h) {
  char x = 0;
  std::istringstream in(s);
  int a = 0, b = 0;
  if (!(in >> a >> x >> b) || (x != 'x' && x != 'X') || a <= 0 || b <= 0 || a > 16384 || b > 16384 || !in.eof())
    throw InputError("--res '" + s + "': expected WxH, e.g. 256x256");
  *w = a;
  *h = b;
}

}  // namespace

std::string Setting::config_key() const {
  std::ostringstream k;
  k << (lambert ? "L" : "S") << ".r" << residual << ".n" << npca << ".i" << spmm_images << ".h" << hemicube;
  return k.str();
}

std::vector<Setting> parse_settings(const std::string& list, int max_npca, int reference_spp) {
  std::vector<Setting> out;
  std::set<std::string> seen;
  auto add = [&](Setting s) {
    if (seen.insert(s.label).second) out.push_back(s);
  };
  auto npca_row = [&](int k) {
    Setting s;
    s.group = "residual";
    s.npca = k;
    s.label = "npca=" + std::to_string(k);
    add(s);
  };
  std::function<void(const std::string&)> token = [&](const std::string& raw) {
    std::string t = raw;
    std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    Setting s;
    if (t == "all") {
      for (const char* g : {"table4", "spp", "tables", "slots", "table3"}) token(g);
    } else if (t == "table4") {
      token("no-res");
      token("npca=all");
    } else if (t == "table3") {
      for (const char* g : {"lambert", "no-res", "full"}) token(g);
    } else if (t == "tables") {
      token("buffers");
      token("images");
    } else if (t == "slots") {
      token("grid");
      token("hemicube");
    } else if (t == "spp") {
      token("spp=1.." + std::to_string(reference_spp));
    } else if (t == "full") {
      s.group = "residual";
      s.label = "full";
      add(s);
    } else if (t == "no-res" || t == "nores" || t == "no-residual" || t == "residual-off") {
      s.group = "residual";
      s.residual = false;
      s.label = "no-res";
      add(s);
    } else if (t.rfind("npca=", 0) == 0) {
      std::string v = t.substr(5);
      if (v == "all") {
        for (int k = 0; k <= max_npca; ++k) npca_row(k);
      } else if (v == "max") {
        npca_row(max_npca);
      } else {
        auto r = parse_range(v, raw);
        if (r.second > max_npca)
          throw InputError("--settings '" + raw + "': the scene's SPMMs store at most " + std::to_string(max_npca) +
                           " PCA terms");
        for (int k = r.first; k <= r.second; ++k) npca_row(k);
      }
    } else if (t.rfind("spp=", 0) == 0) {
      auto r = parse_range(t.substr(4), raw);
      if (r.first < 1) throw InputError("--settings '" + raw + "': spp must be >= 1");
      if (r.first == r.second) {
        s.group = "spp";
        s.spp = r.first;
        s.label = "spp=" + std::to_string(r.first);
        add(s);
      } else {
        for (long k = r.first; k <= r.second; k *= 2) {
          Setting q;
          q.group = "spp";
          q.spp = int(k);
          q.label = "spp=" + std::to_string(k);
          add(q);
        }
      }
    } else if (t == "buffers" || t == "images") {
      s.group = "tables";
      s.spmm_images = t == "images" ? 1 : 0;
      s.label = t;
      add(s);
    } else if (t == "grid" || t == "hemicube") {
      s.group = "slots";
      s.hemicube = t == "hemicube";
      s.label = t;
      add(s);
    } else if (t == "lambert" || t == "rt") {
      s.group = "rt";
      s.lambert = true;
      s.label = "lambert";
      add(s);
    } else if (t == "fp16" || t == "half") {
      throw InputError("--settings '" + raw + "': fp16 SPMM tables do not exist yet (the tables are float32)");
    } else if (t.empty()) {
      throw InputError("--settings: empty entry in '" + list + "'");
    } else {
      throw InputError("--settings '" + raw +
                       "': unknown setting (known: full, no-res, npca=K|A..B|all|max, spp=K|A..B, buffers, images, "
                       "grid, hemicube, lambert, groups table4, table3, tables, slots, spp, all)");
    }
  };
  std::istringstream in(list);
  std::string tok;
  while (std::getline(in, tok, ',')) {
    while (!tok.empty() && std::isspace(static_cast<unsigned char>(tok.back()))) tok.pop_back();
    size_t b = tok.find_first_not_of(" \t");
    token(b == std::string::npos ? std::string() : tok.substr(b));
  }
  if (out.empty()) throw InputError("--settings: no settings given");
  return out;
}

Metrics compare(const Image& test, const Image& ref) {
  Metrics m;
  m.rmse = rmse(test, ref);
  m.rmse_srgb8 = rmse(srgb8(test), srgb8(ref));
  m.mssim = mssim(test, ref, 1.0);
  m.flip = flip_ldr(ref, test);
  return m;
}

double ls_slope(const std::vector<double>& x, const std::vector<double>& y) {
  size_t n = std::min(x.size(), y.size());
  if (n < 2) return 0;
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= double(n);
  my /= double(n);
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < n; ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
  }
  return sxx > 0 ? sxy / sxx : 0;
}

Slope fit_slope(const std::string& est, const std::vector<ConvergencePoint>& pts, int R) {
  Slope s;
  s.estimator = est;
  double at_r = -1;
  for (const auto& p : pts)
    if (p.estimator == est && p.spp == R) at_r = p.rmse;
  // rmse(n)^2 ~ V/n + V/R for two independent runs of the same estimator, so rmse(R) = sqrt 2 x
  // the reference's own noise.
  s.floor = at_r >= 0 ? at_r / std::sqrt(2.0) : 0;
  std::vector<double> xr, yr, xc, yc;
  for (const auto& p : pts) {
    if (p.estimator != est || !(p.rmse > 0)) continue;
    if (16 * p.spp <= R) {
      xr.push_back(std::log10(double(p.spp)));
      yr.push_back(std::log10(p.rmse));
      s.raw_max_spp = std::max(s.raw_max_spp, p.spp);
    }
    double c2 = p.rmse * p.rmse - s.floor * s.floor;
    if (at_r >= 0 && 4 * p.spp <= R && c2 > 0) {
      xc.push_back(std::log10(double(p.spp)));
      yc.push_back(0.5 * std::log10(c2));
      s.corrected_max_spp = std::max(s.corrected_max_spp, p.spp);
    }
  }
  s.raw = ls_slope(xr, yr);
  s.raw_points = int(xr.size());
  s.corrected = ls_slope(xc, yc);
  s.corrected_points = int(xc.size());
  return s;
}

namespace {

struct Measured {
  Image image, area, ao;  // area/ao only for the progressive run
  std::string variant;
  std::vector<double> frame_ms;  // interleaved timing phase (image phase until then)
  double device_ms = 0;
  double seconds = 0;             // render time of the image's frames
  uint64_t primary = 0, shadow = 0, ao_rays = 0;
};

struct Ctx {
  clx::Context& cl;
  const ReportScene& scene;
  const ReportScene* lambert = nullptr;
  RenderSettings base;
  std::ostream& log;
  bool quiet;
};

RenderSettings settings_for(const Ctx& c, const Setting& s, uint32_t seed) {
  RenderSettings rs = c.base;
  rs.residual = s.residual;
  rs.npca = s.npca;
  rs.spmm_images = s.spmm_images;
  rs.spmm_hemicube = s.hemicube;
  rs.seed = seed;
  return rs;
}

// Resolves the full image and, when the scene has lights and AO, the light-only and AO-only
// images from the same accumulation planes (resolve scales light planes by emission and the
// ambient plane by the ambient radiance; neither change resets, paper section 4.1).
void resolve_parts(Renderer& r, Image* full, Image* area, Image* ao) {
  *full = r.resolve();
  if (!area && !ao) return;
  std::vector<glm::vec3> emit;
  for (size_t k = 0; k < r.light_count(); ++k) emit.push_back(r.light_emission(k));
  glm::vec3 amb = r.settings().ambient;
  if (area) {
    r.set_ambient(glm::vec3(0.0f));
    *area = r.resolve();
    r.set_ambient(amb);
  }
  if (ao) {
    for (size_t k = 0; k < emit.size(); ++k) r.set_light_emission(k, glm::vec3(0.0f));
    *ao = r.resolve();
    for (size_t k = 0; k < emit.size(); ++k) r.set_light_emission(k, emit[k]);
  }
}

std::unique_ptr<Renderer> make_renderer(Ctx& c, const Setting& s, uint32_t seed) {
  const ReportScene& sc = s.lambert ? *c.lambert : c.scene;
  auto r = std::make_unique<Renderer>(c.cl, sc.scene, settings_for(c, s, seed), sc.spmms);
  // Warm-up frame: the first launch of a program/shape costs compile and setup time (PoCL
  // compiles per launch shape, PERFORMANCE-NOTES.md); it is rendered, its rays counted, and
  // then discarded by reset().
  r->render_frame(true);
  return r;
}

// Matched row: renders `spp` frames with `seed` (at least min_frames frames).
Measured measure_matched(Ctx& c, const Setting& s, int spp, uint32_t seed, int min_frames) {
  Measured m;
  auto r = make_renderer(c, s, seed);
  m.variant = r->variant().key();
  m.primary = r->stats().primary_rays;
  m.shadow = r->stats().shadow_rays;
  m.ao_rays = r->stats().ao_rays;
  r->reset();
  c.cl.finish();
  c.cl.reset_stage_times();
  int total = std::max(spp, min_frames);
  bool have = false;
  for (int f = 0; f < total; ++f) {
    r->render_frame(false);
    if (int(r->frames()) == spp) {
      m.image = r->resolve();
      have = true;
    }
  }
  if (!have) m.image = r->resolve();
  m.frame_ms = r->stats().frame_ms;
  c.cl.finish();
  for (const auto& st : c.cl.stage_times())
    if (st.name == "render_frame") m.device_ms = st.total_ms / double(std::max(1, total));
  return m;
}

}  // namespace

std::string table4_markdown(const ReportResult& r) {
  std::ostringstream md;
  md << "| N_PCA | FPS | MSSIM | RMSE | RMSE (8-bit sRGB) | FLIP | ms/frame |\n";
  md << "|---|---|---|---|---|---|---|\n";
  std::vector<const Row*> rows;
  for (const Row& w : r.rows)
    if (w.setting.group == "residual" && !w.setting.residual) rows.push_back(&w);
  std::vector<std::pair<int, const Row*>> np;
  bool have_max = false;
  for (const Row& w : r.rows)
    if (w.setting.label.rfind("npca=", 0) == 0) {
      int k = w.setting.npca < 0 ? r.max_npca : w.setting.npca;
      have_max |= k == r.max_npca;
      np.emplace_back(k, &w);
    }
  if (!have_max)
    for (const Row& w : r.rows)
      if (w.setting.label == "full") np.emplace_back(r.max_npca, &w);
  std::stable_sort(np.begin(), np.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::map<const Row*, int> nk;
  for (const auto& p : np) {
    rows.push_back(p.second);
    nk[p.second] = p.first;
  }
  for (const Row* w : rows) {
    std::string name = w->setting.residual ? std::to_string(nk[w]) : "no-RES";
    double fps = w->ms_median > 0 ? 1000.0 / w->ms_median : 0;
    md << "| " << name << " | " << fmt(fps, 2) << " | " << fmt(w->m.mssim, 3) << " | " << gfmt(w->m.rmse, 4)
       << " | " << fmt(w->m.rmse_srgb8, 3) << " | " << fmt(w->m.flip, 4) << " | " << fmt(w->ms_median, 2) << " |\n";
  }
  return md.str();
}

ReportResult run_report(const ReportOptions& o, std::ostream& log) {
  if (o.outdir.empty()) throw InputError("--outdir is required");
  if (o.reference_spp < 1) throw InputError("--reference-spp must be >= 1");
  if (o.frames < 1) throw InputError("--frames must be >= 1");
  ReportResult res;
  parse_res(o.res, &res.width, &res.height);
  if (res.width < 11 || res.height < 11)
    throw InputError("--res '" + o.res + "': MSSIM needs at least 11 x 11 pixels");
  ReportScene scene = load_report_scene(o.scene, o.materials, o.synth_res);
  res.scene_label = scene.label;
  int max_npca = 0;
  double bf = 0;
  for (const auto& m : scene.spmms) {
    max_npca = std::max<int>(max_npca, int(std::min<uint32_t>(m.npca, 8)));
    bf += mean_basis_functions(m);
  }
  res.max_npca = max_npca;
  res.mean_bf = scene.spmms.empty() ? 0 : bf / double(scene.spmms.size());
  const int R = o.reference_spp;
  std::vector<Setting> settings = parse_settings(o.settings, max_npca, R);

  Image user_ref;
  if (!o.reference.empty()) {
    user_ref = read_image(o.reference);
    if (user_ref.width != res.width || user_ref.height != res.height)
      throw InputError(o.reference + ": the reference image is " + std::to_string(user_ref.width) + "x" +
                       std::to_string(user_ref.height) + " but the report renders " + o.res +
                       " (give --res " + std::to_string(user_ref.width) + "x" + std::to_string(user_ref.height) +
                       " or a reference of that size)");
    if (user_ref.channels < 3)
      throw InputError(o.reference + ": the reference image needs RGB channels (it has " +
                       std::to_string(user_ref.channels) + ")");
    if (user_ref.channels > 3) {  // drop alpha
      Image t = make_image(user_ref.width, user_ref.height, 3);
      for (int y = 0; y < t.height; ++y)
        for (int x = 0; x < t.width; ++x)
          for (int ch = 0; ch < 3; ++ch) t.at(x, y, ch) = user_ref.at(x, y, ch);
      user_ref = t;
    }
  }
  mkdirs(o.outdir);
  mkdirs(o.outdir + "/images");

  auto cl = clx::Context::create(o.device);
  cl->set_quiet(true);
  res.device = cl->info().name;
  // Equal configurations share one render: N_PCA >= stored is "all", the device's own table
  // layout is the default.
  for (Setting& s : settings) {
    if (s.npca >= max_npca) s.npca = -1;
    if (s.spmm_images == (cl->policy().use_images ? 1 : 0)) s.spmm_images = -1;
  }
  ReportScene lambert;
  bool need_lambert = false;
  for (const auto& s : settings) need_lambert |= s.lambert;
  if (need_lambert) lambert = lambertian_twin(scene);
  Ctx c{*cl, scene, need_lambert ? &lambert : nullptr, RenderSettings{}, log, o.quiet};
  c.base.width = res.width;
  c.base.height = res.height;
  c.base.ao = !o.no_ao;
  auto say = [&](const std::string& s) {
    if (!o.quiet) log << "spmmrt report: " << s << std::endl;
  };
  say(scene.label + ", " + std::to_string(res.width) + "x" + std::to_string(res.height) + ", device '" + res.device +
      "', " + std::to_string(settings.size()) + " settings, reference " +
      (o.reference.empty() ? "full residual at " + std::to_string(R) + " spp" : o.reference));

  // Reference: the full residual (all PCA terms), device table layout, grid slots, seed o.seed.
  Setting refset;
  refset.label = "full";
  refset.group = "residual";
  std::map<std::string, Measured> cache;
  Image ref = user_ref, ref_area, ref_ao;
  bool parts = false;
  if (o.reference.empty()) {
    say("reference: " + std::to_string(R) + " spp ...");
    auto r = make_renderer(c, refset, o.seed);
    Measured m;
    m.variant = r->variant().key();
    m.primary = r->stats().primary_rays;
    m.shadow = r->stats().shadow_rays;
    m.ao_rays = r->stats().ao_rays;
    r->reset();
    cl->finish();
    cl->reset_stage_times();
    int total = std::max(R, o.frames);
    for (int f = 0; f < total; ++f) {
      r->render_frame(false);
      if (int(r->frames()) == R) {
        bool lights = r->light_count() > 0;
        resolve_parts(*r, &m.image, lights ? &m.area : nullptr, c.base.ao ? &m.ao : nullptr);
        parts = lights && c.base.ao;
      }
    }
    m.frame_ms = r->stats().frame_ms;
    cl->finish();
    for (const auto& st : cl->stage_times())
      if (st.name == "render_frame") m.device_ms = st.total_ms / double(total);
    ref = m.image;
    ref_area = m.area;
    ref_ao = m.ao;
    res.reference_desc = "full residual (N_PCA " + std::to_string(max_npca) + "), " + std::to_string(R) +
                         " spp, seed " + std::to_string(o.seed) + ", variant " + m.variant;
    cache[refset.config_key()] = std::move(m);
  } else {
    res.reference_desc = "user image " + o.reference;
  }
  {
    ImageMetadata meta;
    meta.set(kMetaSamples, std::to_string(R));
    meta.set(kMetaSeed, std::to_string(o.seed));
    meta.set(kMetaSoftware, "spmmrt 0.1.0 report");
    write_image(o.outdir + "/reference.png", ref, meta);
    write_image(o.outdir + "/reference.exr", ref, meta);
  }

  // Matched rows: same seed and spp as the reference, so identical sample positions; the
  // difference is the setting's, not the noise's (docs/ERROR-VS-TIME.md).
  for (const Setting& s : settings) {
    if (s.spp > 0) continue;
    std::string key = s.config_key();
    if (!cache.count(key)) {
      say("setting " + s.label + ": " + std::to_string(R) + " spp ...");
      cache[key] = measure_matched(c, s, R, o.seed, 1);
    }
  }
  for (auto& kv : cache) {
    kv.second.seconds = 0;
    for (size_t f = 0; f < kv.second.frame_ms.size() && int(f) < R; ++f) kv.second.seconds += kv.second.frame_ms[f] / 1000.0;
  }

  // Interleaved timing: one warmed-up renderer per configuration, then o.frames rounds of one
  // frame each in turn, so that load changes on a shared machine hit every configuration alike
  // (timing each configuration in its own block let them drift by 2x on the build machine).
  std::map<std::string, std::vector<double>> timed_ms;
  std::map<std::string, double> timed_dev;
  // Table 3's exact per-stage device times: the full setting once more on the wavefront
  // pipeline (one kernel per stage), timed in the same interleaved rounds.
  std::map<std::string, double> wf_group_ms;
  std::vector<double> wf_ms;
  double wf_dev = 0;
  {
    const Setting* full_setting = nullptr;
    bool have_lambert = false;
    for (const Setting& s : settings) {
      if (s.label == "full") full_setting = &s;
      if (s.lambert) have_lambert = true;
    }
    std::unique_ptr<Renderer> wf_timer;
    if (full_setting && have_lambert) {
      RenderSettings rs = settings_for(c, *full_setting, o.seed);
      rs.pipeline = "wavefront";
      wf_timer = std::make_unique<Renderer>(c.cl, c.scene.scene, rs, c.scene.spmms);
      wf_timer->render_frame(false);  // warm-up (first launch of each shape)
      wf_timer->reset();
      res.wavefront_variant = wf_timer->variant().key() + " (wavefront)";
    }
    std::map<std::string, Setting> configs;
    bool have_spp = false;
    for (const Setting& s : settings) {
      if (s.spp > 0) have_spp = true;
      else configs.emplace(s.config_key(), s);
    }
    if (have_spp) configs.emplace(refset.config_key(), refset);
    std::vector<std::pair<std::string, std::unique_ptr<Renderer>>> timers;
    for (const auto& kv : configs) {
      timers.emplace_back(kv.first, make_renderer(c, kv.second, o.seed));
      timers.back().second->reset();
    }
    say("interleaved timing: " + std::to_string(timers.size()) + " configurations x " + std::to_string(o.frames) +
        " frames ...");
    for (int f = 0; f < o.frames; ++f) {
      for (auto& t : timers) {
        cl->finish();
        cl->reset_stage_times();
        t.second->render_frame(false);
        timed_ms[t.first].push_back(t.second->stats().frame_ms.back());
        for (const auto& st : cl->stage_times())
          if (st.name == "render_frame") timed_dev[t.first] += st.total_ms / double(o.frames);
      }
      if (wf_timer) {
        cl->finish();
        cl->reset_stage_times();
        wf_timer->render_frame(false);
        wf_ms.push_back(wf_timer->stats().frame_ms.back());
        for (const auto& st : cl->stage_times()) {
          std::string g = wavefront_stage_group(st.name);
          if (g.empty()) continue;
          wf_group_ms[g] += st.total_ms / double(o.frames);
          wf_dev += st.total_ms / double(o.frames);
        }
      }
    }
  }
  res.wavefront_ms = median(wf_ms);
  res.wavefront_device_ms = wf_dev;
  for (const Setting& s : settings) {
    if (s.spp > 0) continue;
    std::string key = s.config_key();
    Measured& mm = cache[key];
    mm.frame_ms = timed_ms[key];
    mm.device_ms = timed_dev[key];
    const Measured& m = cache[key];
    Row w;
    w.setting = s;
    w.variant = m.variant;
    w.spp = R;
    w.seed = o.seed;
    w.frames_timed = int(m.frame_ms.size());
    w.ms_median = median(m.frame_ms);
    w.ms_min = m.frame_ms.empty() ? 0 : *std::min_element(m.frame_ms.begin(), m.frame_ms.end());
    w.ms_max = m.frame_ms.empty() ? 0 : *std::max_element(m.frame_ms.begin(), m.frame_ms.end());
    w.device_ms = m.device_ms;
    w.seconds = m.seconds;
    w.primary_rays = m.primary;
    w.shadow_rays = m.shadow;
    w.ao_rays = m.ao_rays;
    w.m = compare(m.image, ref);
    if (o.images) {
      w.image = "images/" + file_label(s.label) + ".png";
      write_image(o.outdir + "/" + w.image, m.image);
    }
    res.rows.push_back(w);
  }

  // Progressive rows: one run of the reference configuration with seed + 1 (independent of the
  // reference), resolved at every listed spp and at every power of two up to the largest.
  int max_spp = 0;
  std::set<int> listed;
  for (const Setting& s : settings)
    if (s.spp > 0) {
      max_spp = std::max(max_spp, s.spp);
      listed.insert(s.spp);
    }
  if (max_spp > 0) {
    if (max_spp > R) say("warning: spp rows beyond the reference's " + std::to_string(R) + " spp measure mostly its noise");
    std::set<int> at = listed;
    for (int k = 1; k <= max_spp; k *= 2) at.insert(k);
    say("progressive run: " + std::to_string(max_spp) + " spp, seed " + std::to_string(o.seed + 1) + " ...");
    auto r = make_renderer(c, refset, o.seed + 1);
    uint64_t prim = r->stats().primary_rays, shad = r->stats().shadow_rays, aor = r->stats().ao_rays;
    std::string variant = r->variant().key();
    r->reset();
    cl->finish();
    cl->reset_stage_times();
    double secs = 0;
    std::vector<double> ms_all;
    std::map<int, Image> kept;
    std::map<int, double> secs_at;
    const std::vector<uint8_t> mask = emitter_mask(ref);
    size_t masked = 0;
    for (uint8_t m : mask) masked += m;
    res.masked_pixels = masked;
    while (int(r->frames()) < max_spp) {
      r->render_frame(false);
      secs += r->stats().frame_ms.back() / 1000.0;
      int n = int(r->frames());
      if (!at.count(n)) continue;
      Image full, area, ao;
      resolve_parts(*r, &full, parts ? &area : nullptr, parts ? &ao : nullptr);
      secs_at[n] = secs;
      auto add = [&](const std::string& e, const Image& a, const Image& b) {
        ConvergencePoint p;
        p.estimator = e;
        p.spp = n;
        p.seconds = secs;
        p.rmse = rmse_unmasked(a, b, mask);
        p.mssim = mssim(a, b, 1.0);
        res.convergence.push_back(p);
      };
      add("full", full, ref);
      if (parts) {
        add("area_light", area, ref_area);
        add("ao", ao, ref_ao);
      }
      if (listed.count(n)) kept[n] = full;
    }
    // ms per frame from the interleaved timing of the reference configuration; seconds are
    // this run's own render time.
    std::vector<double> fm = timed_ms[refset.config_key()];
    double dev = timed_dev[refset.config_key()];
    for (const Setting& s : settings) {
      if (s.spp <= 0) continue;
      Row w;
      w.setting = s;
      w.variant = variant;
      w.spp = s.spp;
      w.seed = o.seed + 1;
      w.frames_timed = int(fm.size());
      w.ms_median = median(fm);
      w.ms_min = *std::min_element(fm.begin(), fm.end());
      w.ms_max = *std::max_element(fm.begin(), fm.end());
      w.device_ms = dev;
      w.seconds = secs_at[s.spp];
      w.primary_rays = prim;
      w.shadow_rays = shad;
      w.ao_rays = aor;
      w.m = compare(kept[s.spp], ref);
      if (o.images) {
        w.image = "images/" + file_label(s.label) + ".png";
        write_image(o.outdir + "/" + w.image, kept[s.spp]);
      }
      res.rows.push_back(w);
    }
    for (const char* e : {"area_light", "ao", "full"}) {
      bool any = false;
      for (const auto& p : res.convergence) any |= p.estimator == e;
      if (any) res.slopes.push_back(fit_slope(e, res.convergence, R));
    }
  }

  // Table 3 (paper section 5.2): RT = all-Lambertian, RT+BF = residual off, RT+BF+RES = full.
  const Row *rt = nullptr, *bfr = nullptr, *full = nullptr;
  for (const Row& w : res.rows) {
    if (w.setting.lambert) rt = &w;
    if (w.setting.label == "no-res") bfr = &w;
    if (w.setting.label == "full") full = &w;
  }
  if (rt && bfr && full) {
    double t_rt = rt->ms_median, t_bf = bfr->ms_median, t_full = full->ms_median;
    auto row = [&](const char* name, const Row* w, double partial) {
      Table3Row t;
      t.name = name;
      t.ms = w->ms_median;
      t.partial_ms = partial;
      t.partial_pct = t_full > 0 ? 100.0 * partial / t_full : 0;
      t.fps = w->ms_median > 0 ? 1000.0 / w->ms_median : 0;
      t.device_ms = w->device_ms;
      t.primary_rays = w->primary_rays;
      t.shadow_rays = w->shadow_rays;
      t.ao_rays = w->ao_rays;
      res.table3.push_back(t);
    };
    row("RT", rt, t_rt);
    row("RT+BF", bfr, t_bf - t_rt);
    row("RT+BF+RES", full, t_full - t_bf);
    if (!wf_ms.empty()) {
      const char* groups[3] = {"ray tracing", "basis", "residual"};
      for (int i = 0; i < 3; ++i) {
        res.table3[i].stage_ms = wf_group_ms[groups[i]];
        res.table3[i].stage_pct = wf_dev > 0 ? 100.0 * res.table3[i].stage_ms / wf_dev : 0;
      }
    }
  }

  // ---- files -------------------------------------------------------------------------------
  {
    std::ofstream f(o.outdir + "/report.csv");
    f << "setting,group,residual,npca,tables,slots,lambert,spp,seed,frames_timed,ms_per_frame,ms_min,ms_max,fps,"
         "device_ms_per_frame,seconds,rmse,rmse_srgb8,mssim,flip,primary_rays,shadow_rays,ao_rays,variant,image\n";
    for (const Row& w : res.rows) {
      const Setting& s = w.setting;
      f << s.label << "," << s.group << "," << (s.lambert ? "n/a" : s.residual ? "on" : "off") << ","
        << (s.npca < 0 ? std::to_string(max_npca) : std::to_string(s.npca)) << ","
        << (s.spmm_images < 0 ? "device" : s.spmm_images ? "images" : "buffers") << ","
        << (s.hemicube ? "hemicube" : "grid") << "," << (s.lambert ? 1 : 0) << "," << w.spp << "," << w.seed << ","
        << w.frames_timed << "," << gfmt(w.ms_median) << "," << gfmt(w.ms_min) << "," << gfmt(w.ms_max) << ","
        << gfmt(w.ms_median > 0 ? 1000.0 / w.ms_median : 0) << "," << gfmt(w.device_ms) << "," << gfmt(w.seconds)
        << "," << gfmt(w.m.rmse, 8) << "," << gfmt(w.m.rmse_srgb8, 8) << "," << gfmt(w.m.mssim, 10) << ","
        << gfmt(w.m.flip, 8) << "," << w.primary_rays << "," << w.shadow_rays << "," << w.ao_rays << ","
        << w.variant << "," << w.image << "\n";
    }
  }
  {
    std::ofstream f(o.outdir + "/convergence.csv");
    f << "estimator,spp,seconds,rmse,mssim\n";
    for (const auto& p : res.convergence)
      f << p.estimator << "," << p.spp << "," << gfmt(p.seconds, 8) << "," << gfmt(p.rmse, 8) << ","
        << gfmt(p.mssim, 10) << "\n";
  }
  {
    std::ofstream f(o.outdir + "/slopes.csv");
    f << "estimator,slope_raw,raw_points,raw_max_spp,slope_corrected,corrected_points,corrected_max_spp,"
         "reference_noise_rmse\n";
    for (const auto& s : res.slopes)
      f << s.estimator << "," << gfmt(s.raw, 5) << "," << s.raw_points << "," << s.raw_max_spp << ","
        << gfmt(s.corrected, 5) << "," << s.corrected_points << "," << s.corrected_max_spp << "," << gfmt(s.floor, 6)
        << "\n";
  }
  {
    std::ofstream f(o.outdir + "/table3.csv");
    f << "row,ms_per_frame,partial_ms,partial_pct,fps,device_ms_render_frame,wavefront_stage_device_ms,"
         "wavefront_stage_pct,primary_rays,shadow_rays,ao_rays\n";
    for (const auto& t : res.table3)
      f << t.name << "," << gfmt(t.ms) << "," << gfmt(t.partial_ms) << "," << gfmt(t.partial_pct, 4) << ","
        << gfmt(t.fps) << "," << gfmt(t.device_ms) << "," << (t.stage_ms < 0 ? "n/a" : gfmt(t.stage_ms)) << ","
        << (t.stage_ms < 0 ? "n/a" : gfmt(t.stage_pct, 4)) << "," << t.primary_rays << "," << t.shadow_rays << ","
        << t.ao_rays << "\n";
  }
  std::string t4 = table4_markdown(res);
  {
    std::ofstream f(o.outdir + "/table4.md");
    f << t4;
  }

  // Plots (perf/report/plot.py, matplotlib).
  std::string script = o.plot_script.empty() ? std::string(SPMMRT_REPORT_PLOT_SCRIPT) : o.plot_script;
  if (const char* e = std::getenv("SPMMRT_PLOT_SCRIPT")) if (o.plot_script.empty() && *e) script = e;
  // "auto": the first of python3 (PATH) and /usr/bin/python3 that imports matplotlib (a PATH
  // python3 from pyenv or a venv often lacks Debian's python3-matplotlib).
  std::string python = o.python;
  if (python == "auto") {
    python.clear();
    for (const char* cand : {"python3", "/usr/bin/python3"}) {
      std::string probe = std::string("'") + cand + "' -c 'import matplotlib' >/dev/null 2>&1";
      int st = std::system(probe.c_str());
      if (WIFEXITED(st) && WEXITSTATUS(st) == 0) {
        python = cand;
        break;
      }
    }
  }
  if (o.python.empty()) {
    res.plot_message = "plots skipped (--python '')";
  } else if (python.empty()) {
    res.plot_message = "plots skipped: no python3 with matplotlib found (tried python3 and /usr/bin/python3; "
                       "install python3-matplotlib or give --python)";
  } else if (script.empty() || !std::ifstream(script).good()) {
    res.plot_message = "plots skipped: plot script '" + script + "' not found (set SPMMRT_PLOT_SCRIPT)";
  } else {
    std::string cmd = "'" + python + "' '" + script + "' '" + o.outdir + "'" + (o.quiet ? " >/dev/null" : "") + " 2>&1";
    int st = std::system(cmd.c_str());
    int code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    if (code == 0) {
      res.plots = true;
      res.plot_message = "plots written by " + script;
    } else if (code == 127) {
      res.plot_message = "plots skipped: '" + python + "' was not found (install python3 and python3-matplotlib)";
    } else {
      res.plot_message = "plots skipped: '" + python + " " + script + "' failed with exit code " +
                         std::to_string(code) + " (is python3-matplotlib installed?)";
    }
  }
  if (!res.plots) log << "spmmrt report: warning: " << res.plot_message << "; CSV and Markdown were written" << std::endl;

  // report.md
  {
    std::ofstream md(o.outdir + "/report.md");
    md << "# Error against run time: " << res.scene_label << "\n\n";
    md << "Generated by `spmmrt report` (docs/ERROR-VS-TIME.md explains the method).\n\n";
    md << "- resolution: " << res.width << "x" << res.height << ", device: " << res.device << "\n";
    md << "- reference: " << res.reference_desc << "\n";
    md << "- SPMM materials: " << scene.spmms.size() << ", mean basis functions per texel (#BF): " << fmt(res.mean_bf, 2)
       << ", PCA terms stored: " << max_npca << "\n";
    md << "- matched rows (residual, tables, slots, lambert): " << R << " spp with the reference's seed " << o.seed
       << " (identical sample positions, so the noise largely cancels and the error is the setting's)\n";
    md << "- progressive rows (spp=K): one run with seed " << o.seed + 1 << ", independent of the reference\n";
    md << "- ms/frame: median wall time (enqueue to finish) of " << o.frames
       << " frames per configuration, timed round robin across configurations after one warm-up frame each;"
          " FPS = 1000 / ms. The machine may be shared: compare rows of one report.\n";
    md << "- RMSE on linear radiance; RMSE (8-bit sRGB) on the displayed 0..255 codes (the paper's scale);"
          " MSSIM on linear radiance with data_range 1; FLIP = mean LDR-FLIP.\n";
    md << "- fp16 tables: not measured, they do not exist yet.\n\n";
    md << "## Table 4: residual quality (paper section 5.2)\n\n" << t4 << "\n";
    md << "## All settings\n\n| setting | ms/frame | FPS | spp | seconds | RMSE | RMSE (8-bit) | MSSIM | FLIP | image |\n";
    md << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const Row& w : res.rows)
      md << "| " << w.setting.label << " | " << fmt(w.ms_median, 2) << " | "
         << fmt(w.ms_median > 0 ? 1000.0 / w.ms_median : 0, 2) << " | " << w.spp << " | " << fmt(w.seconds, 2) << " | "
         << gfmt(w.m.rmse, 4) << " | " << fmt(w.m.rmse_srgb8, 3) << " | " << fmt(w.m.mssim, 4) << " | "
         << fmt(w.m.flip, 4) << " | " << (w.image.empty() ? "" : "![](" + w.image + ")") << " |\n";
    md << "\n";
    if (!res.table3.empty()) {
      md << "## Table 3: partial times by subtraction (paper section 5.2)\n\n";
      md << "RT = every SPMM replaced by a Lambertian of its mean albedo (same rays); BF = (residual off) - RT; "
            "RES = (full) - (residual off). Percentages of the full frame time.\n\n";
      md << "Exact per-stage device times: the full setting rendered once more on the wavefront pipeline "
            "(`--pipeline wavefront`, one kernel per stage), timed in the same interleaved rounds; RT = generate, "
            "intersect, shade, occlusion, accumulate; BF = SPMM texel, expand, the per-model basis kernels, sum; "
            "RES = view slots, light slots + PCA residual. Percentages of the wavefront's device time.\n\n";
      md << "| #BF | part | frame ms | partial ms | % | FPS | device ms (render_frame) | wavefront stage device ms | wavefront % | rays/frame (primary, shadow, AO) |\n";
      md << "|---|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& t : res.table3)
        md << "| " << fmt(res.mean_bf, 2) << " | " << t.name << " | " << fmt(t.ms, 2) << " | " << fmt(t.partial_ms, 2)
           << " | " << fmt(t.partial_pct, 1) << " | " << fmt(t.fps, 2) << " | " << fmt(t.device_ms, 2) << " | "
           << (t.stage_ms < 0 ? std::string("n/a") : fmt(t.stage_ms, 2)) << " | "
           << (t.stage_ms < 0 ? std::string("n/a") : fmt(t.stage_pct, 1)) << " | " << t.primary_rays << ", "
           << t.shadow_rays << ", " << t.ao_rays << " |\n";
      md << "\n";
      if (res.wavefront_ms > 0)
        md << "Wavefront run (" << res.wavefront_variant << "): " << fmt(res.wavefront_ms, 2)
           << " ms/frame wall, " << fmt(res.wavefront_device_ms, 2)
           << " ms/frame device over all stages; the megakernel's full row: " << fmt(res.table3.back().ms, 2)
           << " ms/frame.\n\n";
    }
    if (!res.slopes.empty()) {
      md << "## Convergence of the progressive estimators\n\n";
      md << "Slope of log RMSE against log spp (Monte Carlo: -0.5). `raw`: fit over spp <= R/16, where the "
            "reference's own noise is at most 1/16 of the error variance; `corrected`: fit over spp <= R/4 of "
            "sqrt(rmse^2 - floor^2), floor = rmse(R)/sqrt 2 (two independent runs of the same estimator).\n\n";
      md << "Convergence RMSE leaves out " << res.masked_pixels << " of " << res.width * res.height
         << " pixels: the emitter seen directly (reference > 1) and their neighbours, whose pixel-coverage noise "
            "is antialiasing, not the light or AO estimator. MSSIM uses every pixel.\n\n";
      md << "| estimator | slope (raw) | points | max spp | slope (corrected) | points | max spp | reference noise RMSE |\n";
      md << "|---|---|---|---|---|---|---|---|\n";
      for (const auto& s : res.slopes)
        md << "| " << s.estimator << " | " << fmt(s.raw, 3) << " | " << s.raw_points << " | " << s.raw_max_spp << " | "
           << fmt(s.corrected, 3) << " | " << s.corrected_points << " | " << s.corrected_max_spp << " | "
           << gfmt(s.floor, 4) << " |\n";
      md << "\n| estimator | spp | seconds | RMSE | MSSIM |\n|---|---|---|---|---|\n";
      for (const auto& p : res.convergence)
        md << "| " << p.estimator << " | " << p.spp << " | " << fmt(p.seconds, 3) << " | " << gfmt(p.rmse, 4) << " | "
           << fmt(p.mssim, 4) << " |\n";
      md << "\n";
    }
    md << "## Plots\n\n";
    if (res.plots) {
      md << "![error against time](error_vs_time.png)\n\n";
      if (!res.convergence.empty())
        md << "![error against samples](convergence_spp.png)\n\n![error against seconds](convergence_seconds.png)\n\n";
    } else {
      md << res.plot_message << "\n\n";
    }
    md << "Reference: ![](reference.png)\n";
  }
  say("wrote " + o.outdir + "/report.md");
  return res;
}

}  // namespace spmmrt::report
