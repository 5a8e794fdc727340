// `spmmrt report`: error against run time for a list of quality settings (issue 4), shaped after
// the paper's Tables 3 and 4 (section 5.2): per setting the median ms per frame, RMSE, MSSIM and
// LDR-FLIP against a reference; convergence of the progressive estimators; Table 3 partial times
// by the subtraction method. Files written and the method: docs/ERROR-VS-TIME.md.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "image/image.h"

namespace spmmrt::report {

// One quality setting. Everything not named keeps the reference configuration: full residual,
// all stored PCA terms, the device's table layout, grid slot search, the SPMM materials.
struct Setting {
  std::string label;   // "no-res", "npca=2", "spp=16", "buffers", "images", "grid", "hemicube", "lambert", "full"
  std::string group;   // "residual", "spp", "tables", "slots", "rt"
  bool residual = true;
  int npca = -1;        // -1: all stored
  int spp = 0;          // > 0: a progressive row at this many samples (independent seed); 0: matched row
  int spmm_images = -1; // -1 device policy, 0 buffers, 1 images
  bool hemicube = false;
  bool lambert = false; // all SPMM bindings replaced by Lambertian of the same mean albedo
  std::string config_key() const;  // rows with equal keys share one render
};

// Comma-separated tokens:
//   full | no-res | npca=K | npca=A..B | npca=all (0..max) | npca=max
//   spp=K | spp=A..B (powers of two from A to B) | buffers | images | grid | hemicube | lambert
//   groups: table4 (= no-res,npca=0..max)  table3 (= lambert,no-res,full)  tables (= buffers,images)
//           slots (= grid,hemicube)  spp (= spp=1..R)  all (= table4,spp,tables,slots,table3)
//   fp16 is rejected: fp16 tables do not exist yet.
// max_npca: PCA terms stored (largest over the scene's SPMMs); reference_spp: R.
// Duplicates (same label) are dropped. Throws InputError naming the token.
std::vector<Setting> parse_settings(const std::string& list, int max_npca, int reference_spp);

struct ReportOptions {
  std::string scene;                   // "" / "builtin", "sphere:PRESET", or a glTF file
  std::vector<std::string> materials;  // --material bindings (FILE may be preset:NAME)
  std::string settings = "all";
  std::string outdir;
  std::string res = "256x256";
  int frames = 16;             // at least this many timed frames per setting (after one warm-up)
  int reference_spp = 1024;    // spp of the reference and of every matched row
  std::string reference;       // user reference image (must have the render's size); "" = render one
  uint32_t seed = 0;           // reference and matched rows; progressive rows use seed + 1
  bool no_ao = false;
  uint32_t synth_res = 32;     // texels per side of synthesized presets
  std::string device;
  std::string python = "auto";  // interpreter for perf/report/plot.py; "auto" = probe; "" = no plots
  std::string plot_script;         // "" = the source tree's perf/report/plot.py
  bool images = true;              // write each row's PNG
  bool quiet = false;
};

struct Metrics {
  double rmse = 0;        // linear radiance, all pixels and channels
  double rmse_srgb8 = 0;  // on 8-bit sRGB codes 0..255 (the displayed image; the paper's scale)
  double mssim = 1;       // linear, data_range 1 (Wang 2004, skimage-equal)
  double flip = 0;        // mean LDR-FLIP
};
Metrics compare(const Image& test, const Image& reference);

struct Row {
  Setting setting;
  std::string variant;
  int spp = 0;
  uint32_t seed = 0;
  int frames_timed = 0;
  double ms_median = 0, ms_min = 0, ms_max = 0;
  double device_ms = 0;    // mean device time of the render_frame stage per frame
  double seconds = 0;      // render time to reach spp (sum of frame times)
  uint64_t primary_rays = 0, shadow_rays = 0, ao_rays = 0;  // per frame (the warm-up frame)
  Metrics m;
  std::string image;       // file name under the output directory
};

struct ConvergencePoint {
  std::string estimator;   // "area_light", "ao", "full"
  int spp = 0;
  double seconds = 0;
  double rmse = 0;         // over the pixels outside the emitter mask (ReportResult::masked_pixels)
  double mssim = 0;        // every pixel
};

// Least-squares slope of log10(rmse) against log10(spp).
struct Slope {
  std::string estimator;
  double raw = 0;            // fit over spp <= R / 16 (reference noise <= 1/16 of the variance)
  int raw_points = 0, raw_max_spp = 0;
  double corrected = 0;      // fit over spp <= R / 4 of sqrt(rmse^2 - floor^2)
  int corrected_points = 0, corrected_max_spp = 0;
  double floor = 0;          // reference noise RMSE = rmse(R) / sqrt 2 (independent seeds)
};
Slope fit_slope(const std::string& estimator, const std::vector<ConvergencePoint>& pts, int reference_spp);
// Least squares slope of y on x (both already logs); 0 for fewer than 2 points.
double ls_slope(const std::vector<double>& x, const std::vector<double>& y);

struct Table3Row {
  std::string name;          // "RT", "RT+BF", "RT+BF+RES"
  double ms = 0, partial_ms = 0, partial_pct = 0, fps = 0, device_ms = 0;
  // exact device ms per frame of the row's part, measured on the wavefront pipeline (same
  // full setting): RT = ray-tracing stages, BF = basis stages, RES = residual stages; -1 = not run
  double stage_ms = -1, stage_pct = 0;
  uint64_t primary_rays = 0, shadow_rays = 0, ao_rays = 0;
};

struct ReportResult {
  std::string scene_label, device, reference_desc;
  int width = 0, height = 0;
  double mean_bf = 0;
  int max_npca = 0;
  size_t masked_pixels = 0;  // left out of the convergence RMSE (emitters seen directly)
  std::vector<Row> rows;
  std::vector<ConvergencePoint> convergence;
  std::vector<Slope> slopes;
  std::vector<Table3Row> table3;
  double wavefront_ms = 0;         // median wall ms/frame of the wavefront run (0: not run)
  double wavefront_device_ms = 0;  // its device ms per frame over all stages
  std::string wavefront_variant;
  bool plots = false;
  std::string plot_message;
};

// Renders, measures and writes into o.outdir: report.csv, report.md, table4.md, convergence.csv,
// table3.csv, images/*.png, reference.png/.exr, and (when python3 + matplotlib run)
// error_vs_time.png, convergence_spp.png, convergence_seconds.png. Progress goes to `log`.
ReportResult run_report(const ReportOptions& o, std::ostream& log);

// Table-4 shaped Markdown (N_PCA no-RES, 0, 1, ... with FPS, MSSIM, RMSE, then extra columns).
std::string table4_markdown(const ReportResult& r);

}  // namespace spmmrt::report
