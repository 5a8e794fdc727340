// `spmmrt report` (library and command) and `spmmrt render --error-out` (label report).
// Oracles: closed forms (slope of synthetic power laws, the albedo of all-Lambert SPMMs), the
// identity "same seed, same spp, same configuration => identical image" (RMSE 0, MSSIM 1), and
// the Monte Carlo property that the error against an independent reference falls with spp.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/run_spmmrt.h"
#include "image/image.h"
#include "report/report.h"
#include "report/scenes.h"
#include "scene/scene.h"
#include "spmm/synth.h"

using namespace spmmrt;
using namespace spmmrt::report;

namespace {

const std::string kExe = spmmrt::testing::spmmrt_exe();
const std::string kTmp = std::string(SPMMRT_BINARY_DIR) + "/tests/report/tmp";

using Result = spmmrt::testing::CommandResult;
Result run(const std::string& args) { return spmmrt::testing::run_spmmrt(args); }

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

bool exists(const std::string& path) { return std::ifstream(path).good(); }

// CSV as header + rows of name -> value.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  std::string f;
  while (std::getline(s, f, ',')) out.push_back(f);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

Csv read_csv(const std::string& path) {
  Csv c;
  std::ifstream f(path);
  std::string line;
  if (!std::getline(f, line)) return c;
  c.header = split(line);
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    auto v = split(line);
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < c.header.size() && i < v.size(); ++i) row[c.header[i]] = v[i];
    c.rows.push_back(row);
  }
  return c;
}

const std::map<std::string, std::string>* find_row(const Csv& c, const std::string& key, const std::string& value) {
  for (const auto& r : c.rows)
    if (r.count(key) && r.at(key) == value) return &r;
  return nullptr;
}

double num(const std::map<std::string, std::string>& r, const std::string& k) { return std::stod(r.at(k)); }

// One small report shared by several tests (rendered once per process).
const std::string& small_report() {
  // ctest runs every test in its own process: a report newer than the executable is reused;
  // otherwise it is rendered into a private directory and renamed into place.
  static std::string dir;
  if (dir.empty()) {
    dir = kTmp + "/small";
    struct stat a {}, b {};
    bool fresh = ::stat((dir + "/report.md").c_str(), &a) == 0 && ::stat(kExe.c_str(), &b) == 0 &&
                 a.st_mtime > b.st_mtime;
    if (!fresh) {
      std::string tmp = kTmp + "/small.tmp" + std::to_string(::getpid());
      std::system(("mkdir -p " + kTmp + " && rm -rf " + tmp).c_str());
      Result r = run("report --settings no-res,full,spp=1..16 --outdir " + tmp +
                     " --res 32x24 --reference-spp 64 --frames 3 --quiet");
      EXPECT_EQ(r.code, 0) << r.output;
      std::system(("rm -rf " + dir + " && mv " + tmp + " " + dir).c_str());
    }
  }
  return dir;
}

}  // namespace

// ---- settings --------------------------------------------------------------------------------

TEST(ReportSettings, GroupsExpandToThePaperRows) {
  auto s = parse_settings("table4", 4, 1024);
  ASSERT_EQ(s.size(), 6u);  // no-RES, N_PCA 0..4 (Table 4's rows)
  EXPECT_EQ(s[0].label, "no-res");
  EXPECT_FALSE(s[0].residual);
  for (int k = 0; k <= 4; ++k) {
    EXPECT_EQ(s[size_t(k) + 1].label, "npca=" + std::to_string(k));
    EXPECT_EQ(s[size_t(k) + 1].npca, k);
  }
  auto p = parse_settings("spp=1..1024", 4, 1024);
  ASSERT_EQ(p.size(), 11u);  // powers of two 1..1024
  EXPECT_EQ(p.back().spp, 1024);
  auto all = parse_settings("all", 4, 256);
  std::map<std::string, int> labels;
  for (const auto& x : all) labels[x.label]++;
  for (const char* l : {"no-res", "npca=0", "npca=4", "spp=1", "spp=256", "buffers", "images", "grid", "hemicube",
                        "lambert", "full"})
    EXPECT_EQ(labels[l], 1) << l;
  auto t3 = parse_settings("table3", 4, 16);
  ASSERT_EQ(t3.size(), 3u);
  EXPECT_TRUE(t3[0].lambert);
}

TEST(ReportSettings, RejectsUnknownAndFp16WithAClearMessage) {
  try {
    parse_settings("full,fp16", 4, 16);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fp16"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("do not exist yet"), std::string::npos);
  }
  EXPECT_THROW(parse_settings("npca=9", 4, 16), InputError);
  EXPECT_THROW(parse_settings("spp=0", 4, 16), InputError);
  EXPECT_THROW(parse_settings("bogus", 4, 16), InputError);
  EXPECT_THROW(parse_settings("", 4, 16), InputError);
}

// ---- slopes ----------------------------------------------------------------------------------

TEST(ReportSlope, LeastSquaresRecoversAPowerLaw) {
  std::vector<double> x, y;
  for (int k = 0; k < 8; ++k) {
    x.push_back(k * std::log10(2.0));
    y.push_back(-0.5 * x.back() + 0.3);
  }
  EXPECT_NEAR(ls_slope(x, y), -0.5, 1e-12);
}

TEST(ReportSlope, NoiseFloorCorrectionIsExactForTheMonteCarloModel) {
  // Two independent runs of one unbiased estimator: E rmse(n)^2 = V/n + V/R.
  const double V = 0.04;
  const int R = 1024;
  std::vector<ConvergencePoint> pts;
  for (int n = 1; n <= R; n *= 2) pts.push_back({"ao", n, 0.01 * n, std::sqrt(V / n + V / R), 0.0});
  Slope s = fit_slope("ao", pts, R);
  EXPECT_NEAR(s.floor, std::sqrt(V / R), 1e-12);
  EXPECT_NEAR(s.corrected, -0.5, 1e-9);  // sqrt(rmse^2 - floor^2) = sqrt(V/n) exactly
  EXPECT_EQ(s.raw_points, 7);            // n = 1..64 <= R/16
  EXPECT_EQ(s.raw_max_spp, 64);
  // The reference's noise flattens the raw slope slightly (at n = 64 it is 1/16 of the variance).
  EXPECT_LT(s.raw, -0.47);
  EXPECT_GT(s.raw, -0.5);
}

// ---- scenes ----------------------------------------------------------------------------------

TEST(ReportScenes, MeanAlbedoOfAnAllLambertSpmmIsTheSumOfItsWeights) {
  // Flat heightfield: zero residual (synth.h); then every dictionary entry is made Lambert with
  // the normal along z, so BTF = sum_j alpha_j cos(theta_i) / pi and its hemispherical
  // integral is sum_j alpha_j (the midpoint rule in cos theta integrates it exactly).
  spmm::SynthOptions so;
  so.resolution = 8;
  so.relief = 0.0f;
  spmm::Material m = spmm::synth_preset("leather", so);
  for (auto& c : m.clusters)
    for (auto& f : c.dictionary) {
      f.model = spmm::Model::Lambert;
      f.params = {0, 0, 0, 0};
      f.normal = {0, 0, 1};
    }
  const int wc = m.rgb_weights ? 3 : 1;
  std::array<double, 3> expect{0, 0, 0};
  for (size_t t = 0; t < m.texels(); ++t)
    for (uint32_t k = 0; k < m.num_functions[t]; ++k)
      for (int ch = 0; ch < 3; ++ch)
        expect[size_t(ch)] += m.weights[(t * m.max_functions + k) * size_t(wc) + size_t(wc == 3 ? ch : 0)];
  for (double& e : expect) e /= double(m.texels());
  auto a = spmm_mean_albedo(m, 4, 8);
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(a[size_t(ch)], expect[size_t(ch)], 1e-5 * (1 + expect[size_t(ch)]));
}

TEST(ReportScenes, LambertianTwinKeepsGeometryAndDropsSpmm) {
  ReportScene s = load_report_scene("builtin", {});
  ASSERT_EQ(s.spmms.size(), 2u);
  ReportScene t = lambertian_twin(s);
  EXPECT_TRUE(t.spmms.empty());
  EXPECT_EQ(t.scene.triangles.size(), s.scene.triangles.size());
  for (size_t i = 0; i < t.scene.materials.size(); ++i) {
    EXPECT_EQ(t.scene.materials[i].spmm, -1);
    if (s.scene.materials[i].spmm >= 0) {
      glm::vec3 c = t.scene.materials[i].base_color;
      EXPECT_GT(c.x, 0.0f);
      EXPECT_LE(c.x, 1.0f);
    }
  }
}

TEST(ReportScenes, SphereSceneAndPresetBindings) {
  ReportScene s = load_report_scene("sphere:metal-weave", {});
  ASSERT_EQ(s.spmms.size(), 1u);
  EXPECT_EQ(s.scene.materials[1].name, "sphere");
  EXPECT_EQ(s.scene.materials[1].spmm, 0);
  ReportScene b = load_report_scene("sphere:wool", {"floor=preset:corduroy:2"});
  ASSERT_EQ(b.spmms.size(), 2u);
  EXPECT_EQ(b.scene.materials[0].spmm, 1);
  EXPECT_FLOAT_EQ(b.scene.materials[0].spmm_uv_scale, 2.0f);
  EXPECT_THROW(load_report_scene("sphere:nonexistent", {}), InputError);
  EXPECT_THROW(load_report_scene("sphere:wool", {"nomaterial=preset:wool"}), InputError);
}

// ---- the command -----------------------------------------------------------------------------

TEST(ReportCommand, WritesAllFilesWithTheExpectedColumns) {
  const std::string& d = small_report();
  for (const char* f : {"report.csv", "report.md", "table4.md", "convergence.csv", "slopes.csv", "table3.csv",
                        "reference.png", "reference.exr", "images/no-res.png", "images/full.png", "images/spp-1.png",
                        "images/spp-16.png"})
    EXPECT_TRUE(exists(d + "/" + f)) << f;
  Csv c = read_csv(d + "/report.csv");
  for (const char* col : {"setting", "ms_per_frame", "fps", "spp", "seconds", "rmse", "rmse_srgb8", "mssim", "flip",
                          "image"}) {
    bool found = false;
    for (const auto& h : c.header) found |= h == col;
    EXPECT_TRUE(found) << col;
  }
  EXPECT_EQ(c.rows.size(), 2u + 5u);  // no-res, full, spp 1..16
  for (const auto& r : c.rows) {
    EXPECT_GT(num(r, "ms_per_frame"), 0.0);
    EXPECT_GE(num(r, "frames_timed"), 3.0);
  }
  Csv cv = read_csv(d + "/convergence.csv");
  EXPECT_EQ(cv.header, (std::vector<std::string>{"estimator", "spp", "seconds", "rmse", "mssim"}));
  EXPECT_EQ(cv.rows.size(), 15u);  // area_light, ao, full at 1, 2, 4, 8, 16
  Csv sl = read_csv(d + "/slopes.csv");
  EXPECT_EQ(sl.rows.size(), 3u);
}

TEST(ReportCommand, MarkdownTableHasTheShapeOfTable4) {
  std::string t4 = slurp(small_report() + "/table4.md");
  std::istringstream in(t4);
  std::string l0, l1, l2, l3;
  std::getline(in, l0);
  std::getline(in, l1);
  std::getline(in, l2);
  std::getline(in, l3);
  EXPECT_EQ(l0.rfind("| N_PCA | FPS | MSSIM | RMSE |", 0), 0u) << l0;
  EXPECT_EQ(l1.rfind("|---|", 0), 0u);
  EXPECT_EQ(l2.rfind("| no-RES |", 0), 0u) << l2;
  EXPECT_EQ(l3.rfind("| 4 |", 0), 0u) << l3;  // the full residual: N_PCA = max stored
  std::string md = slurp(small_report() + "/report.md");
  EXPECT_NE(md.find("## Table 4"), std::string::npos);
  EXPECT_NE(md.find("## Convergence"), std::string::npos);
  EXPECT_NE(md.find("fp16"), std::string::npos);
}

TEST(ReportCommand, ReferenceRowHasZeroErrorAndErrorFallsWithSpp) {
  Csv c = read_csv(small_report() + "/report.csv");
  auto* full = find_row(c, "setting", "full");
  ASSERT_NE(full, nullptr);
  EXPECT_EQ(num(*full, "rmse"), 0.0);
  EXPECT_EQ(num(*full, "mssim"), 1.0);
  EXPECT_EQ(num(*full, "flip"), 0.0);
  auto* nores = find_row(c, "setting", "no-res");
  ASSERT_NE(nores, nullptr);
  EXPECT_GT(num(*nores, "rmse"), 0.0);  // the built-in boxes have a residual
  double e1 = num(*find_row(c, "setting", "spp=1"), "rmse");
  double e16 = num(*find_row(c, "setting", "spp=16"), "rmse");
  EXPECT_GT(e1, e16);
  // Per estimator (emitter pixels masked): Monte Carlo error from 1 to 16 spp falls by
  // sqrt((1 + 1/R) / (1/16 + 1/R)) = 3.6 in expectation for R = 64; asserted loosely.
  Csv cv = read_csv(small_report() + "/convergence.csv");
  for (const char* est : {"full", "ao", "area_light"}) {
    double c1 = 0, c4 = 0, c16 = 0;
    for (const auto& r : cv.rows) {
      if (r.at("estimator") != est) continue;
      if (r.at("spp") == "1") c1 = num(r, "rmse");
      if (r.at("spp") == "4") c4 = num(r, "rmse");
      if (r.at("spp") == "16") c16 = num(r, "rmse");
    }
    EXPECT_GT(c1, c4) << est;
    EXPECT_GT(c4, c16) << est;
    EXPECT_GT(c1 / c16, 2.0) << est;
  }
  double m1 = num(*find_row(c, "setting", "spp=1"), "mssim");
  double m16 = num(*find_row(c, "setting", "spp=16"), "mssim");
  EXPECT_LT(m1, m16);
}

TEST(ReportCommand, AcceptsAUserReferenceAndRejectsAWrongSize) {
  const std::string& d = small_report();
  // The rendered reference given back as the user's: the full row (same seed, same spp) is
  // the same image, so its error is exactly 0.
  std::string out = kTmp + "/user";
  Result r = run("report --settings full --outdir " + out + " --res 32x24 --reference-spp 64 --frames 2 --quiet "
                 "--python '' --reference " + d + "/reference.exr");
  ASSERT_EQ(r.code, 0) << r.output;
  Csv c = read_csv(out + "/report.csv");
  ASSERT_EQ(c.rows.size(), 1u);
  EXPECT_EQ(num(c.rows[0], "rmse"), 0.0);
  EXPECT_NE(slurp(out + "/report.md").find("user image"), std::string::npos);
  Result w = run("report --settings full --outdir " + kTmp + "/wrong --res 40x24 --reference-spp 4 --quiet "
                 "--reference " + d + "/reference.exr");
  EXPECT_EQ(w.code, 2) << w.output;
  EXPECT_NE(w.output.find("reference image is 32x24"), std::string::npos) << w.output;
  EXPECT_NE(w.output.find("40x24"), std::string::npos) << w.output;
  Result bad = run("report --settings fp16 --outdir " + kTmp + "/bad --res 32x24 --quiet");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("fp16"), std::string::npos);
}

TEST(ReportCommand, Table3BySubtraction) {
  std::string out = kTmp + "/t3";
  Result r = run("report --settings table3 --outdir " + out + " --res 24x24 --reference-spp 4 --frames 3 --quiet --python ''");
  ASSERT_EQ(r.code, 0) << r.output;
  Csv c = read_csv(out + "/table3.csv");
  ASSERT_EQ(c.rows.size(), 3u);
  EXPECT_EQ(c.rows[0].at("row"), "RT");
  EXPECT_EQ(c.rows[1].at("row"), "RT+BF");
  EXPECT_EQ(c.rows[2].at("row"), "RT+BF+RES");
  // the partial times add up to the full frame time (the paper's stacked bars)
  double sum = num(c.rows[0], "partial_ms") + num(c.rows[1], "partial_ms") + num(c.rows[2], "partial_ms");
  EXPECT_NEAR(sum, num(c.rows[2], "ms_per_frame"), 1e-5 * num(c.rows[2], "ms_per_frame") + 1e-9);  // CSV: 6 digits
  // same rays: the Lambertian twin traces the same primary and AO rays
  EXPECT_EQ(c.rows[0].at("primary_rays"), c.rows[2].at("primary_rays"));
  EXPECT_EQ(c.rows[0].at("ao_rays"), c.rows[2].at("ao_rays"));
  // Exact per-stage device times from the wavefront run: every part took device time, and the
  // three groups cover every wavefront stage (their shares add up to 100%).
  double pct = 0;
  for (const auto& row : c.rows) {
    EXPECT_GT(num(row, "wavefront_stage_device_ms"), 0.0) << row.at("row");
    pct += num(row, "wavefront_stage_pct");
  }
  EXPECT_NEAR(pct, 100.0, 0.02);  // CSV: 4 significant digits each
  std::ifstream md(out + "/report.md");
  std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Wavefront run ("), std::string::npos);
}

TEST(ReportCommand, PlotsOrAClearWarning) {
  std::string out = kTmp + "/noplot";
  Result r = run("report --settings full,spp=1..2 --outdir " + out + " --res 16x16 --reference-spp 4 --frames 1 "
                 "--python /nonexistent/python3");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("plots skipped"), std::string::npos) << r.output;
  EXPECT_TRUE(exists(out + "/report.csv"));
  EXPECT_TRUE(exists(out + "/report.md"));
  EXPECT_FALSE(exists(out + "/error_vs_time.png"));
  // Plots when a python3 with matplotlib exists (Debian: /usr/bin/python3 + python3-matplotlib).
  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0) {
    for (const char* f : {"error_vs_time.png", "convergence_spp.png", "convergence_seconds.png"})
      EXPECT_TRUE(exists(small_report() + "/" + f)) << f;
  }
}

// ---- render --error-out ----------------------------------------------------------------------

TEST(ErrorOut, OneLinePerPassWithTheHeader) {
  std::system(("mkdir -p " + kTmp).c_str());
  std::string ref = kTmp + "/eo_ref.exr", csv = kTmp + "/eo.csv";
  std::remove(csv.c_str());
  Result a = run("render --spp 5 --res 24x16 --seed 2 --quiet -o " + ref);
  ASSERT_EQ(a.code, 0) << a.output;
  Result b = run("render --spp 5 --res 24x16 --seed 2 --quiet -o " + kTmp + "/eo.png --reference " + ref +
                 " --error-out " + csv);
  ASSERT_EQ(b.code, 0) << b.output;
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "spp,seconds,rmse,mssim");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(f, line)) rows.push_back(split(line));
  ASSERT_EQ(rows.size(), 5u);
  double last_s = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 4u);
    EXPECT_EQ(std::stoi(rows[i][0]), int(i) + 1);
    double s = std::stod(rows[i][1]);
    EXPECT_GE(s, last_s);
    last_s = s;
  }
  // same seed and spp as the reference: the last pass is the reference itself
  EXPECT_EQ(std::stod(rows[4][2]), 0.0);
  EXPECT_EQ(std::stod(rows[4][3]), 1.0);
  EXPECT_GT(std::stod(rows[0][2]), 0.0);
  // appending keeps one header
  Result c = run("render --spp 2 --res 24x16 --seed 2 --quiet -o " + kTmp + "/eo.png --reference " + ref +
                 " --error-out " + csv);
  ASSERT_EQ(c.code, 0) << c.output;
  std::string all = slurp(csv);
  EXPECT_EQ(all.find("spp,seconds"), 0u);
  EXPECT_EQ(all.find("spp,seconds", 1), std::string::npos);
  Result wrong = run("render --spp 1 --res 20x16 --quiet -o " + kTmp + "/eo.png --reference " + ref + " --error-out " + csv);
  EXPECT_EQ(wrong.code, 2);
}
