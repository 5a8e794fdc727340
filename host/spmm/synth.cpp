// Procedural SPMM presets with a PCA residual (synth.h explains the ground truth).
//
// Pipeline per preset:
//   1. a periodic tile: height h(u, v) (tile units) and a material class per point;
//   2. per texel: normal from the heightfield slope, class, smooth noise, feature id;
//   3. clusters = (class, slope orientation bin) with small clusters merged;
//   4. per cluster a dictionary from the class template: "slope" entries get the cluster's
//      tilted normals (two tilts, at the 30% and 80% quantiles of the texel tilts along the
//      cluster's mean azimuth), others the macro normal; weights are sparse and RGB;
//   5. visibility of each texel along each slot direction by marching the heightfield;
//   6. the residual (ground truth minus basis sum) per cluster: mean + top-npca components.
// Basis functions are evaluated with the kernel header brdf/brdf.h in double (the same bodies
// the device runs in float; ARCHITECTURE.md practices 1-2).
#define SPMM_REAL double
#include "spmm/synth.h"

#include <Eigen/Dense>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <numeric>
#include <thread>

#include "brdf/brdf.h"
#include "scene/scene.h"
#include "spmm/format.h"

namespace spmmrt::spmm {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr uint32_t kSynthMaxFunctions = 8;  // cap on basis functions per texel
constexpr double kFlatTiltDeg = 10.0;       // normals closer than this to +z form the flat bin
constexpr double kMaxTiltDeg = 75.0;        // basis normals are kept at most this far from +z
constexpr double kInterreflection = 0.5;    // k_ir of synth.h

using RGB = std::array<float, 3>;

// Runs task(order[i]) for every i on up to two threads (the machine's cores, at most the number
// of tasks), handing out the tasks in the given order. Each task writes only its own outputs, so
// the results are the same as a serial loop, bit for bit, whatever the number of threads. The
// first exception a task throws is rethrown here once all threads have stopped.
template <class Task>
void run_tasks(const std::vector<size_t>& order, const Task& task) {
  const size_t nthreads = std::min<size_t>({order.size(), 2, std::max(1u, std::thread::hardware_concurrency())});
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  auto work = [&] {
    for (size_t i; !failed.load() && (i = next.fetch_add(1)) < order.size();) {
      try {
        task(order[i]);
      } catch (...) {
        if (!failed.exchange(true)) error = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < nthreads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

// ---- hashing and periodic noise ---------------------------------------------------------

uint32_t mix32(uint32_t x) {  // "lowbias32" integer hash (C. Wellons, hash-prospector)
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}
uint32_t hash3(int a, int b, uint32_t seed) {
  return mix32(uint32_t(a) * 0x9e3779b1u ^ mix32(uint32_t(b) + 0x632be5abu) ^ mix32(seed));
}
double unit_hash(int a, int b, uint32_t seed) { return (hash3(a, b, seed) >> 8) * (1.0 / 16777216.0); }

int wrap(int i, int n) { return ((i % n) + n) % n; }

// Value noise on a period x period lattice over the unit tile, smoothstep-interpolated: tiles.
double value_noise(double u, double v, int period, uint32_t seed) {
  const double x = u * period, y = v * period;
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const double sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  auto at = [&](int i, int j) { return unit_hash(wrap(i, period), wrap(j, period), seed); };
  const double a = at(x0, y0), b = at(x0 + 1, y0), c = at(x0, y0 + 1), d = at(x0 + 1, y0 + 1);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}
// Three-octave fractal noise in [0, 1].
double fbm(double u, double v, int period, uint32_t seed) {
  double s = 0, w = 1, tw = 0;
  for (int o = 0; o < 3; ++o) {
    s += w * value_noise(u, v, period << o, seed + 101u * o);
    tw += w;
    w *= 0.5;
  }
  return s / tw;
}

double frac(double x) { return x - std::floor(x); }
double clamp01(double x) { return x < 0 ? 0 : (x > 1 ? 1 : x); }
double smoothstep(double a, double b, double x) {
  const double t = clamp01((x - a) / (b - a));
  return t * t * (3 - 2 * t);
}
RGB scale(RGB c, double s) { return {float(c[0] * s), float(c[1] * s), float(c[2] * s)}; }
RGB lerp(RGB a, RGB b, double t) {
  return {float(a[0] + (b[0] - a[0]) * t), float(a[1] + (b[1] - a[1]) * t),
          float(a[2] + (b[2] - a[2]) * t)};
}
const RGB kZero{0, 0, 0};

// ---- preset definitions -------------------------------------------------------------------

struct TilePoint {
  double h = 0;          // height, tile units (before relief)
  int cls = 0;           // material class
  int sub = 0;           // variant within the class (e.g. ribbon direction), for the weights
  uint32_t feature = 0;  // rib / stitch / cell / ribbon id (colour variation)
};

struct TexelInfo {
  double u = 0, v = 0;   // texel centre, tile units
  double top = 0;        // height normalized by the preset amplitude, [0, 1]
  double tilt = 0;       // radians, of the texel normal
  double n1 = 0, n2 = 0; // smooth noise, [0, 1]
  double tone = 0;       // per-feature random value, [0, 1]
  int cls = 0, sub = 0;
  uint32_t feature = 0;
};

struct EntryTemplate {
  Model model;
  std::array<float, kMaxParams> params;
  bool slope_normal;  // true: the cluster's tilted normals; false: the macro normal +z
  std::function<RGB(const TexelInfo&)> weight;  // zero = this texel does not use the entry
};

struct PresetDef {
  std::string name, description;
  std::vector<Model> models;
  double amplitude = 0;  // max height, tile units (normalizes TexelInfo::top)
  std::function<TilePoint(double u, double v)> field;
  std::vector<std::string> class_names;
  std::vector<std::vector<EntryTemplate>> classes;  // entry templates per class
  // Per class: split its texels into slope orientation bins (flat, +x, +y, -x, -y) or keep one
  // cluster (e.g. the bottom of gaps, where tilted normals matter little). Each cluster costs
  // 3 S^2 (npca + 1) floats of residual, so the cluster count is kept to about 4-6.
  std::vector<bool> oriented;
};

// Tube cross-section: height of a yarn / ribbon of half-width r at distance d from its axis.
double tube(double d, double r) {
  const double q = d / r;
  return q >= 1 ? 0.0 : std::sqrt(1 - q * q);
}

// Corduroy: 6 ribs per tile running along v (height varies with u), pile noise on top.
PresetDef make_corduroy(uint32_t seed) {
  PresetDef p;
  p.name = "corduroy";
  p.description = "corduroy: 6 pile ribs along v; Oren-Nayar pile, anisotropic Ward sheen, Lambert";
  p.models = {Model::OrenNayar, Model::Ward, Model::Lambert};
  p.amplitude = 0.035;
  const int ribs = 6;
  p.field = [=](double u, double v) {
    TilePoint t;
    const double q = frac(u * ribs);
    const double s = (q - 0.14) / 0.72;  // rib occupies 72% of the period
    const int rib = int(std::floor(u * ribs));
    if (s > 0 && s < 1) {
      const double prof = std::pow(std::sin(kPi * s), 0.45);  // flat top, steep flanks
      t.h = 0.032 * prof + 0.003 * fbm(u, v, 16, seed + 7);
      t.cls = prof > 0.15 ? 1 : 0;
    } else {
      t.h = 0.0015 * fbm(u, v, 16, seed + 7);
      t.cls = 0;
    }
    t.feature = uint32_t(wrap(rib, ribs));
    return t;
  };
  p.class_names = {"groove", "pile"};
  p.oriented = {false, true};
  const RGB pile{0.42f, 0.26f, 0.13f}, groove{0.10f, 0.06f, 0.035f};
  p.classes.push_back({
      {Model::Lambert, {0, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(groove, 0.8 + 0.4 * t.n1); }},
      {Model::OrenNayar, {0.7f, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return t.n2 > 0.45 ? scale(groove, 1.2 * (t.n2 - 0.3)) : kZero; }},
  });
  p.classes.push_back({
      {Model::OrenNayar, {0.45f, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(pile, (0.85 + 0.3 * t.tone) * (0.8 + 0.4 * t.n1)); }},
      {Model::Ward, {0.12f, 0.5f, 0, 0}, true,
       [=](const TexelInfo& t) { return t.top > 0.3 ? scale(RGB{1, 1, 1}, 0.06 * t.top * t.top) : kZero; }},
      {Model::Lambert, {0, 0, 0, 0}, false,
       [=](const TexelInfo& t) {
         return t.n2 > 0.55 ? scale(RGB{0.12f, 0.09f, 0.06f}, 2 * (t.n2 - 0.55) + 0.2) : kZero;
       }},
  });
  return p;
}

// Wool: stockinette knit, 4 x 5 stitches per tile; each stitch is a V of two slanted yarn legs
// whose tubes interlock with the stitches above and below; ply twist ripples the yarn.
PresetDef make_wool(uint32_t seed) {
  PresetDef p;
  p.name = "wool";
  p.description =
      "wool: stockinette knit (interlocking V loops); Oren-Nayar yarn, Ashikhmin-Shirley and "
      "Lafortune fibre lobes, Lambert fuzz";
  p.models = {Model::Lambert, Model::OrenNayar, Model::Lafortune, Model::AshikhminShirley};
  p.amplitude = 0.04;
  const int cols = 4, rows = 5;
  p.field = [=](double u, double v) {
    TilePoint t;
    const double x = u * cols, y = v * rows;
    const int cx = int(std::floor(x)), cy = int(std::floor(y));
    double best = 0;
    int best_leg = 0, best_cx = cx, best_cy = cy;
    // Legs of this and the neighbouring stitches (a leg spans b in [-0.15, 1.15]).
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const double a = x - (cx + dx), b = y - (cy + dy);  // stitch-local coordinates
        if (b < -0.2 || b > 1.2) continue;
        for (int leg = 0; leg < 2; ++leg) {
          const double sgn = leg ? 1.0 : -1.0;
          const double centre = 0.5 + sgn * 0.32 * b;  // the V opens upwards
          const double d = std::fabs(a - centre) / std::sqrt(1 + 0.32 * 0.32);
          const double taper = smoothstep(-0.2, 0.05, b) * (1 - smoothstep(0.95, 1.2, b));
          // Interlocking: the leg dips where it passes under the loop of the next row.
          const double dip = 1 - 0.25 * smoothstep(0.7, 1.0, b) - 0.15 * (1 - smoothstep(0.0, 0.25, b));
          double hv = tube(d, 0.2) * taper * dip;
          if (hv > 0) hv *= 1 + 0.08 * std::cos(2 * kPi * (6 * b + sgn * 2.5 * d / 0.2));
          if (hv > best) {
            best = hv;
            best_leg = leg;
            best_cx = cx + dx;
            best_cy = cy + dy;
          }
        }
      }
    t.h = 0.036 * best + 0.002 * fbm(u, v, 32, seed + 11);
    t.cls = best > 0.3 ? 1 : 0;
    t.feature = uint32_t(wrap(best_cy, rows) * cols * 2 + wrap(best_cx, cols) * 2 + best_leg);
    return t;
  };
  p.class_names = {"gap", "yarn"};
  p.oriented = {false, true};
  const RGB cream{0.74f, 0.66f, 0.52f}, gap{0.07f, 0.06f, 0.05f};
  p.classes.push_back({
      {Model::Lambert, {0, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(gap, 0.8 + 0.4 * t.n1); }},
      {Model::OrenNayar, {0.9f, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return t.n2 > 0.4 ? scale(gap, 1.5 * (t.n2 - 0.2)) : kZero; }},
  });
  p.classes.push_back({
      {Model::OrenNayar, {0.5f, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(cream, (0.9 + 0.2 * t.tone) * (0.85 + 0.3 * t.n1)); }},
      {Model::AshikhminShirley, {6.0f, 40.0f, 0.04f, 0.25f}, true,
       [=](const TexelInfo& t) { return t.top > 0.35 ? scale(RGB{0.5f, 0.45f, 0.4f}, t.top) : kZero; }},
      {Model::Lafortune, {-0.6f, -0.9f, 0.8f, 8.0f}, true,
       [=](const TexelInfo& t) { return t.n2 > 0.5 ? scale(RGB{1, 1, 1}, 0.08 * (t.n2 - 0.3)) : kZero; }},
      {Model::Lambert, {0, 0, 0, 0}, false,
       [=](const TexelInfo& t) { return t.top < 0.55 ? scale(cream, 0.15 * (1 - t.top)) : kZero; }},
  });
  return p;
}

// Leather: periodic Voronoi grain (7 x 7 jittered cells), domed cells separated by creases,
// fine pores; polished (waxed) patches from low-frequency noise.
PresetDef make_leather(uint32_t seed) {
  PresetDef p;
  p.name = "leather";
  p.description = "leather: Voronoi grain of domed cells and creases; Lambert, Blinn-Phong gloss, "
                  "Cook-Torrance wax";
  p.models = {Model::Lambert, Model::BlinnPhong, Model::CookTorrance};
  p.amplitude = 0.014;
  const int n = 7;
  p.field = [=](double u, double v) {
    TilePoint t;
    const double x = u * n, y = v * n;
    const int cx = int(std::floor(x)), cy = int(std::floor(y));
    auto site = [&](int i, int j, double* sx, double* sy) {
      *sx = i + 0.15 + 0.7 * unit_hash(wrap(i, n), wrap(j, n), seed + 1);
      *sy = j + 0.15 + 0.7 * unit_hash(wrap(i, n), wrap(j, n), seed + 2);
    };
    double f1 = 1e9, ax = 0, ay = 0;
    int bi = cx, bj = cy;
    for (int j = cy - 2; j <= cy + 2; ++j)
      for (int i = cx - 2; i <= cx + 2; ++i) {
        double sx, sy;
        site(i, j, &sx, &sy);
        const double d = std::hypot(x - sx, y - sy);
        if (d < f1) {
          f1 = d;
          ax = sx;
          ay = sy;
          bi = i;
          bj = j;
        }
      }
    // Exact distance to the cell boundary: min over the other sites of the distance to the
    // perpendicular bisector.
    double edge = 1e9;
    for (int j = cy - 2; j <= cy + 2; ++j)
      for (int i = cx - 2; i <= cx + 2; ++i) {
        if (i == bi && j == bj) continue;
        double sx, sy;
        site(i, j, &sx, &sy);
        const double ex = sx - ax, ey = sy - ay, el = std::hypot(ex, ey);
        const double d = ((x - 0.5 * (ax + sx)) * ex + (y - 0.5 * (ay + sy)) * ey) / el;
        edge = std::min(edge, -d);
      }
    const double dome = smoothstep(0.0, 0.22, edge) * (1 - 0.35 * std::min(1.0, f1 * f1));
    t.h = 0.012 * dome + 0.0012 * fbm(u, v, 64, seed + 3);
    t.cls = edge < 0.06 ? 0 : 1;
    t.feature = uint32_t(wrap(bj, n) * n + wrap(bi, n));
    return t;
  };
  p.class_names = {"crease", "cell"};
  p.oriented = {false, true};
  const RGB brown{0.36f, 0.20f, 0.10f}, dark{0.09f, 0.05f, 0.03f};
  p.classes.push_back({
      {Model::Lambert, {0, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(dark, 0.8 + 0.4 * t.n1); }},
      {Model::BlinnPhong, {6.0f, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return t.n1 > 0.5 ? scale(RGB{1, 1, 1}, 0.04 * t.n1) : kZero; }},
  });
  p.classes.push_back({
      {Model::Lambert, {0, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(brown, (0.8 + 0.4 * t.tone) * (0.9 + 0.2 * t.n1)); }},
      {Model::BlinnPhong, {35.0f, 0, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(RGB{1, 1, 1}, 0.05 * (0.5 + t.top)); }},
      {Model::CookTorrance, {0.22f, 0.04f, 0, 0}, false,
       [=](const TexelInfo& t) {
         const double wear = smoothstep(0.45, 0.7, t.n2);
         return wear > 0.02 ? scale(RGB{1, 0.95f, 0.9f}, 0.04 * wear) : kZero;
       }},
  });
  return p;
}

// Metal weave: 4 x 4 blocks of a basket weave, each block three parallel ribbons, orientation
// alternating like a checkerboard; ribbons arch over the block (over/under interlacing).
PresetDef make_metal_weave(uint32_t seed) {
  PresetDef p;
  p.name = "metal-weave";
  p.description = "metal-weave: brass/copper basket weave; anisotropic Ward and Ashikhmin-Shirley "
                  "(brushed), Cook-Torrance metal, Blinn-Phong lacquer";
  p.models = {Model::Ward, Model::CookTorrance, Model::AshikhminShirley, Model::BlinnPhong};
  p.amplitude = 0.022;
  const int blocks = 4, ribbons = 3;
  p.field = [=](double u, double v) {
    TilePoint t;
    const double x = u * blocks, y = v * blocks;
    const int bx = int(std::floor(x)), by = int(std::floor(y));
    const bool along_u = ((bx + by) & 1) == 0;
    const double across = along_u ? frac(y) : frac(x);  // position across the block's ribbons
    const double along = along_u ? frac(x) : frac(y);
    const double w = frac(across * ribbons);
    const int ribbon = int(std::floor(across * ribbons));
    const double prof = tube(std::fabs(w - 0.5), 0.44);
    const double arch = std::sin(kPi * along);
    t.h = prof > 0 ? 0.02 * prof * (0.55 + 0.45 * arch) + 0.0006 * fbm(u, v, 32, seed + 5) : 0.0;
    t.cls = prof > 0.25 ? 1 : 0;
    t.sub = along_u ? 0 : 1;
    t.feature = uint32_t((wrap(by, blocks) * blocks + wrap(bx, blocks)) * ribbons + ribbon);
    return t;
  };
  // Ribbons along u and along v share clusters (by slope); their dictionaries hold both
  // brushing directions and each texel weights the one of its ribbon (TexelInfo::sub).
  p.class_names = {"gap", "ribbon"};
  p.oriented = {false, true};
  const RGB brass{0.80f, 0.60f, 0.30f}, copper{0.85f, 0.50f, 0.38f};
  p.classes.push_back({
      {Model::CookTorrance, {0.45f, 0.5f, 0, 0}, true,
       [=](const TexelInfo& t) { return scale(RGB{0.10f, 0.08f, 0.05f}, 0.8 + 0.4 * t.n1); }},
      {Model::BlinnPhong, {10.0f, 0, 0, 0}, false,
       [=](const TexelInfo& t) { return t.n1 > 0.5 ? scale(RGB{1, 1, 1}, 0.03 * t.n1) : kZero; }},
  });
  std::vector<EntryTemplate> ribbon;
  for (int dir = 0; dir < 2; ++dir) {
    const RGB base = dir == 0 ? brass : copper;
    // Brushed along the ribbon: the narrow lobe width is across the brushing direction.
    const float wx = dir == 0 ? 0.06f : 0.25f, wy = dir == 0 ? 0.25f : 0.06f;
    const float nu = dir == 0 ? 300.0f : 30.0f, nv = dir == 0 ? 30.0f : 300.0f;
    ribbon.push_back({Model::Ward, {wx, wy, 0, 0}, true, [=](const TexelInfo& t) {
                        if (t.sub != dir) return kZero;
                        const double tarnish = smoothstep(0.55, 0.8, t.n2);
                        return scale(lerp(base, RGB{0.3f, 0.3f, 0.25f}, 0.6 * tarnish),
                                     0.5 * (0.8 + 0.4 * t.n1) * (0.9 + 0.2 * t.tone));
                      }});
    ribbon.push_back({Model::AshikhminShirley, {nu, nv, 0.85f, 0.05f}, true, [=](const TexelInfo& t) {
                        return t.sub == dir && t.top > 0.3 ? scale(base, 0.3 * t.top) : kZero;
                      }});
  }
  ribbon.push_back({Model::CookTorrance, {0.15f, 0.85f, 0, 0}, true, [=](const TexelInfo& t) {
                      return scale(t.sub == 0 ? brass : copper, 0.12 * (0.8 + 0.4 * t.tone));
                    }});
  ribbon.push_back({Model::BlinnPhong, {400.0f, 0, 0, 0}, false, [=](const TexelInfo& t) {
                      return t.n2 > 0.6 ? scale(RGB{1, 1, 1}, 0.1 * (t.n2 - 0.5)) : kZero;
                    }});
  p.classes.push_back(ribbon);
  return p;
}

PresetDef make_preset(const std::string& name, uint32_t seed) {
  if (name == "wool") return make_wool(seed);
  if (name == "leather") return make_leather(seed);
  if (name == "corduroy") return make_corduroy(seed);
  if (name == "metal-weave") return make_metal_weave(seed);
  std::string list;
  for (const auto& n : synth_preset_names()) list += (list.empty() ? "" : ", ") + n;
  throw InputError("spmm synth: unknown preset '" + name + "' (known: " + list + ")");
}

// ---- heightfield and visibility ----------------------------------------------------------

// Heights in texel units on a periodic grid with `sub` samples per texel side.
struct HeightGrid {
  int n = 0;    // samples per side
  int sub = 2;  // samples per texel
  std::vector<double> h;
  double hmin = 0, hmax = 0;
  double at(int i, int j) const { return h[size_t(wrap(j, n)) * n + wrap(i, n)]; }
  // Bilinear at texel coordinates (x, y); sample (i, j) sits at texel coords ((i + .5)/sub, ..).
  double sample(double x, double y) const {
    const double gx = x * sub - 0.5, gy = y * sub - 0.5;
    const int i = int(std::floor(gx)), j = int(std::floor(gy));
    const double fx = gx - i, fy = gy - j;
    const double a = at(i, j), b = at(i + 1, j), c = at(i, j + 1), d = at(i + 1, j + 1);
    return (a + (b - a) * fx) * (1 - fy) + (c + (d - c) * fx) * fy;
  }
};

// Fraction of ss x ss points of texel (tx, ty) from which a ray along w (z >= 0) escapes the
// heightfield: a straight march in steps of 1/4 texel until the ray is above the highest point.
double visibility(const HeightGrid& g, int tx, int ty, const std::array<float, 3>& w, int ss) {
  const double wx = w[0], wy = w[1], wz = w[2];
  const double r = std::sqrt(wx * wx + wy * wy);
  if (g.hmax <= g.hmin || r < 1e-9) return 1.0;
  if (wz <= 0) return 0.0;
  const double dx = wx / r, dy = wy / r, rise = wz / r;  // height gained per texel travelled
  const double step = 0.25, bias = 1e-6 * (g.hmax - g.hmin);
  const double smax = std::min((g.hmax - g.hmin) / rise + step, 4.0 * g.n / g.sub);
  int visible = 0;
  for (int b = 0; b < ss; ++b)
    for (int a = 0; a < ss; ++a) {
      const double x0 = tx + (a + 0.5) / ss, y0 = ty + (b + 0.5) / ss;
      const double h0 = g.sample(x0, y0) + bias;
      bool blocked = false;
      for (double s = step; s <= smax; s += step) {
        const double z = h0 + s * rise;
        if (z >= g.hmax) break;
        if (g.sample(x0 + s * dx, y0 + s * dy) > z) {
          blocked = true;
          break;
        }
      }
      visible += !blocked;
    }
  return double(visible) / (ss * ss);
}

std::array<float, 3> dir_from(double tilt, double azimuth) {
  return {float(std::sin(tilt) * std::cos(azimuth)), float(std::sin(tilt) * std::sin(azimuth)),
          float(std::cos(tilt))};
}

// A float unit vector: normalized in double, rounded, then checked by the validator.
std::array<float, 3> unit3(double x, double y, double z) {
  const double l = std::sqrt(x * x + y * y + z * z);
  return {float(x / l), float(y / l), float(z / l)};
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = size_t(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::string fmtd(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6f", x);
  return b;
}

}  // namespace

// ---- PCA ----------------------------------------------------------------------------------

PcaResult pca_rows(size_t n, size_t D, const PcaRowFn& row, uint32_t k, size_t max_sample_rows,
                   uint64_t seed) {
  PcaResult r;
  std::vector<double> buf(D), mean(D, 0.0);
  for (size_t t = 0; t < n; ++t) {
    row(t, buf.data());
    for (size_t d = 0; d < D; ++d) mean[d] += buf[d];
  }
  if (n) for (double& v : mean) v /= double(n);
  r.mean.assign(mean.begin(), mean.end());

  // Components from a sample of rows: eigenvectors of the m x m Gram matrix G = X X^T of the
  // centred sample X give the principal directions b_i = X^T u_i / sqrt(lambda_i) (the
  // "snapshot" form of PCA, cheaper than the D x D covariance when m << D).
  std::vector<size_t> pick(n);
  std::iota(pick.begin(), pick.end(), size_t(0));
  const size_t m = std::min(n, std::max<size_t>(max_sample_rows, 1));
  if (m < n) {
    uint64_t s = seed * 0x9e3779b97f4a7c15ull + 1;
    for (size_t i = 0; i < m; ++i) {  // partial Fisher-Yates with splitmix64
      s += 0x9e3779b97f4a7c15ull;
      uint64_t z = s;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
      z ^= z >> 31;
      std::swap(pick[i], pick[i + size_t(z % (n - i))]);
    }
    pick.resize(m);
    std::sort(pick.begin(), pick.end());
  }
  std::vector<std::vector<double>> basis(k, std::vector<double>(D, 0.0));
  if (m > 0 && k > 0) {
    Eigen::MatrixXd X(m, D);
    for (size_t i = 0; i < m; ++i) {
      row(pick[i], buf.data());
      for (size_t d = 0; d < D; ++d) X(Eigen::Index(i), Eigen::Index(d)) = buf[d] - mean[d];
    }
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(Eigen::Index(m), Eigen::Index(m));
    G.selfadjointView<Eigen::Lower>().rankUpdate(X);
    G = G.selfadjointView<Eigen::Lower>();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
    const Eigen::VectorXd& lam = es.eigenvalues();  // ascending
    const double lmax = std::max(lam(Eigen::Index(m) - 1), 0.0);
    for (uint32_t i = 0; i < k && i < m; ++i) {
      const double l = lam(Eigen::Index(m - 1 - i));
      // Components with (relatively) no variance are left zero: the data has rank < k.
      if (!(l > 1e-10 * lmax) || !(l > 1e-280)) break;
      Eigen::VectorXd b = X.transpose() * es.eigenvectors().col(Eigen::Index(m - 1 - i));
      b /= std::sqrt(l);
      std::copy(b.data(), b.data() + D, basis[i].begin());
    }
    // Re-orthonormalize (modified Gram-Schmidt, twice) against eigen-solver drift.
    for (int pass = 0; pass < 2; ++pass)
      for (uint32_t i = 0; i < k; ++i) {
        auto& bi = basis[i];
        for (uint32_t j = 0; j < i; ++j) {
          const double dp = std::inner_product(bi.begin(), bi.end(), basis[j].begin(), 0.0);
          for (size_t d = 0; d < D; ++d) bi[d] -= dp * basis[j][d];
        }
        const double nn = std::sqrt(std::inner_product(bi.begin(), bi.end(), bi.begin(), 0.0));
        if (nn > 0.5) {
          for (double& v : bi) v /= nn;
        } else {
          std::fill(bi.begin(), bi.end(), 0.0);  // was zero (or degenerate): keep it zero
        }
      }
    // Deterministic signs: the entry of largest magnitude is positive.
    for (auto& bi : basis) {
      size_t arg = 0;
      for (size_t d = 1; d < D; ++d)
        if (std::fabs(bi[d]) > std::fabs(bi[arg])) arg = d;
      if (bi[arg] < 0)
        for (double& v : bi) v = -v;
    }
  }
  r.basis.assign(k, std::vector<float>(D));
  for (uint32_t i = 0; i < k; ++i)
    for (size_t d = 0; d < D; ++d) r.basis[i][d] = float(basis[i][d]);

  // Coefficients against the stored (float) mean and basis, over all rows.
  r.coef.assign(n * k, 0.0f);
  r.captured.assign(k, 0.0);
  std::vector<double> c(D);
  for (size_t t = 0; t < n; ++t) {
    row(t, buf.data());
    for (size_t d = 0; d < D; ++d) {
      c[d] = buf[d] - double(r.mean[d]);
      r.total_variance += c[d] * c[d];
    }
    for (uint32_t i = 0; i < k; ++i) {
      double dp = 0;
      const float* b = r.basis[i].data();
      for (size_t d = 0; d < D; ++d) dp += double(b[d]) * c[d];
      r.coef[t * k + i] = float(dp);
      r.captured[i] += dp * dp;
    }
  }
  r.explained.assign(k, 1.0);
  double acc = 0;
  for (uint32_t i = 0; i < k; ++i) {
    acc += r.captured[i];
    if (r.total_variance > 0) r.explained[i] = std::min(1.0, acc / r.total_variance);
  }
  return r;
}

// ---- presets ------------------------------------------------------------------------------

std::vector<std::string> synth_preset_names() { return {"wool", "leather", "corduroy", "metal-weave"}; }

std::string synth_preset_description(const std::string& name) { return make_preset(name, 1).description; }

std::vector<Model> synth_preset_models(const std::string& name) { return make_preset(name, 1).models; }

Material synth_preset(const std::string& name, const SynthOptions& opt) {
  const std::string ctx = "spmm synth '" + name + "'";
  if (opt.resolution < 4 || opt.resolution > 1024)
    throw InputError(ctx + ": resolution " + std::to_string(opt.resolution) + " outside 4..1024");
  if (opt.npca > kMaxNpca)
    throw InputError(ctx + ": npca " + std::to_string(opt.npca) + " > " + std::to_string(kMaxNpca));
  if (opt.supersample < 1 || opt.supersample > 8)
    throw InputError(ctx + ": supersample " + std::to_string(opt.supersample) + " outside 1..8");
  if (!std::isfinite(opt.relief) || opt.relief < 0 || opt.relief > 10)
    throw InputError(ctx + ": relief outside [0, 10]");
  const PresetDef def = make_preset(name, opt.seed);
  const int res = int(opt.resolution);
  const size_t T = size_t(res) * res;

  Material m;
  m.name = def.name;
  m.width = m.height = uint32_t(res);
  m.slots = bonn_slots();
  m.npca = opt.npca;
  m.rgb_weights = true;
  const size_t S = m.slots.size();

  // 1-2. Heightfield (texel units) and per-texel information.
  HeightGrid g;
  g.sub = 2;
  g.n = res * g.sub;
  g.h.resize(size_t(g.n) * g.n);
  for (int j = 0; j < g.n; ++j)
    for (int i = 0; i < g.n; ++i)
      g.h[size_t(j) * g.n + i] =
          opt.relief * res * def.field((i + 0.5) / g.n, (j + 0.5) / g.n).h;
  g.hmin = *std::min_element(g.h.begin(), g.h.end());
  g.hmax = *std::max_element(g.h.begin(), g.h.end());

  std::vector<TexelInfo> info(T);
  std::vector<std::array<double, 3>> normal(T);
  for (int y = 0; y < res; ++y)
    for (int x = 0; x < res; ++x) {
      const size_t t = size_t(y) * res + x;
      TexelInfo& ti = info[t];
      ti.u = (x + 0.5) / res;
      ti.v = (y + 0.5) / res;
      const TilePoint tp = def.field(ti.u, ti.v);
      ti.cls = tp.cls;
      ti.sub = tp.sub;
      ti.feature = tp.feature;
      ti.top = clamp01(tp.h / def.amplitude);
      ti.n1 = fbm(ti.u, ti.v, 4, opt.seed * 31u + 17u);
      ti.n2 = fbm(ti.u, ti.v, 3, opt.seed * 31u + 29u);
      ti.tone = unit_hash(int(tp.feature), 7, opt.seed + 41u);
      // Slope over one texel by central differences of the bilinear heightfield.
      const double cx = x + 0.5, cy = y + 0.5;
      const double hx = g.sample(cx + 0.5, cy) - g.sample(cx - 0.5, cy);
      const double hy = g.sample(cx, cy + 0.5) - g.sample(cx, cy - 0.5);
      const double l = std::sqrt(hx * hx + hy * hy + 1);
      normal[t] = {-hx / l, -hy / l, 1 / l};
      ti.tilt = std::acos(std::min(1.0, normal[t][2]));
    }

  // 3. Clusters: (class, orientation bin); bin 0 = flat, 1..4 = azimuth quadrants around
  // +x, +y, -x, -y. Clusters with few texels join the class's most populated cluster.
  const int nbins = 5;
  const int ncls = int(def.classes.size());
  std::vector<int> key(T);
  std::vector<size_t> count(size_t(ncls) * nbins, 0);
  for (size_t t = 0; t < T; ++t) {
    int bin = 0;
    if (def.oriented[size_t(info[t].cls)] && info[t].tilt > kFlatTiltDeg * kPi / 180) {
      const double az = std::atan2(normal[t][1], normal[t][0]);
      bin = 1 + wrap(int(std::floor(az / (kPi / 2) + 0.5)), 4);
    }
    key[t] = info[t].cls * nbins + bin;
    ++count[size_t(key[t])];
  }
  const size_t min_texels = std::max<size_t>(8, T / 100);
  for (int c = 0; c < ncls; ++c) {
    int big = c * nbins;
    for (int b = 0; b < nbins; ++b)
      if (count[size_t(c * nbins + b)] > count[size_t(big)]) big = c * nbins + b;
    for (size_t t = 0; t < T; ++t)
      if (info[t].cls == c && count[size_t(key[t])] < min_texels && key[t] != big) key[t] = big;
  }
  std::vector<int> key_to_cluster(size_t(ncls) * nbins, -1);
  std::vector<int> cluster_key;
  {
    std::vector<char> used(size_t(ncls) * nbins, 0);
    for (size_t t = 0; t < T; ++t) used[size_t(key[t])] = 1;
    for (int k = 0; k < ncls * nbins; ++k)
      if (used[size_t(k)]) {
        key_to_cluster[size_t(k)] = int(cluster_key.size());
        cluster_key.push_back(k);
      }
  }
  const size_t C = cluster_key.size();
  m.clusters.resize(C);
  m.cluster_id.resize(T);
  std::vector<std::vector<size_t>> members(C);
  for (size_t t = 0; t < T; ++t) {
    const int c = key_to_cluster[size_t(key[t])];
    m.cluster_id[t] = uint16_t(c);
    members[size_t(c)].push_back(t);
  }

  // 4. Dictionaries. For each template entry: dict index of the low / high tilt variant
  // (equal when the entry has one normal) and the tilt range for interpolation.
  struct ClusterPlan {
    std::vector<int> lo, hi;
    double tlo = 0, thi = 0;
  };
  std::vector<ClusterPlan> plan(C);
  const double max_tilt = kMaxTiltDeg * kPi / 180;
  for (size_t c = 0; c < C; ++c) {
    const int cls = cluster_key[c] / nbins, bin = cluster_key[c] % nbins;
    double sx = 0, sy = 0, sz = 0;
    std::vector<double> tilts;
    for (size_t t : members[c]) {
      sx += normal[t][0];
      sy += normal[t][1];
      sz += normal[t][2];
      tilts.push_back(info[t].tilt);
    }
    const double az = std::atan2(sy, sx);
    const double mean_tilt = std::min(max_tilt, std::atan2(std::hypot(sx, sy), sz));
    ClusterPlan& pl = plan[c];
    bool two = false;
    if (bin != 0) {
      pl.tlo = std::min(max_tilt, quantile(tilts, 0.3));
      pl.thi = std::min(max_tilt, quantile(tilts, 0.8));
      two = pl.thi - pl.tlo > 2.0 * kPi / 180;
    }
    auto& dict = m.clusters[c].dictionary;
    for (const EntryTemplate& et : def.classes[size_t(cls)]) {
      BasisFunction f;
      f.model = et.model;
      f.params = et.params;
      if (!et.slope_normal) {
        f.normal = {0, 0, 1};
        pl.lo.push_back(int(dict.size()));
        pl.hi.push_back(int(dict.size()));
        dict.push_back(f);
      } else if (two) {
        f.normal = dir_from(pl.tlo, az);
        f.normal = unit3(f.normal[0], f.normal[1], f.normal[2]);
        pl.lo.push_back(int(dict.size()));
        dict.push_back(f);
        f.normal = dir_from(pl.thi, az);
        f.normal = unit3(f.normal[0], f.normal[1], f.normal[2]);
        pl.hi.push_back(int(dict.size()));
        dict.push_back(f);
      } else {
        const auto d = dir_from(mean_tilt, az);
        f.normal = unit3(d[0], d[1], d[2]);
        pl.lo.push_back(int(dict.size()));
        pl.hi.push_back(int(dict.size()));
        dict.push_back(f);
      }
    }
  }

  // Sparse RGB weights per texel.
  struct Term {
    int index;
    RGB w;
  };
  std::vector<std::vector<Term>> terms(T);
  uint32_t max_f = 1;
  for (size_t t = 0; t < T; ++t) {
    const size_t c = m.cluster_id[t];
    const int cls = cluster_key[c] / nbins;
    const ClusterPlan& pl = plan[c];
    auto& list = terms[t];
    auto add = [&](int idx, RGB w) {
      for (auto& e : list)
        if (e.index == idx) {
          for (int k = 0; k < 3; ++k) e.w[k] += w[k];
          return;
        }
      list.push_back({idx, w});
    };
    const auto& tmpl = def.classes[size_t(cls)];
    for (size_t e = 0; e < tmpl.size(); ++e) {
      const RGB w = tmpl[e].weight(info[t]);
      if (w[0] <= 0 && w[1] <= 0 && w[2] <= 0) continue;
      if (pl.lo[e] == pl.hi[e]) {
        add(pl.lo[e], w);
        continue;
      }
      // Blend the two tilted normals by where this texel's tilt lies; near the ends only one
      // is used, which keeps most texels sparse.
      double s = clamp01((info[t].tilt - pl.tlo) / (pl.thi - pl.tlo));
      if (s < 0.25) s = 0;
      if (s > 0.75) s = 1;
      if (s < 1) add(pl.lo[e], scale(w, 1 - s));
      if (s > 0) add(pl.hi[e], scale(w, s));
    }
    if (list.empty()) add(pl.lo[0], RGB{0.01f, 0.01f, 0.01f});  // templates' first entry always
    if (list.size() > kSynthMaxFunctions) {
      std::sort(list.begin(), list.end(), [](const Term& a, const Term& b) {
        return a.w[0] + a.w[1] + a.w[2] > b.w[0] + b.w[1] + b.w[2];
      });
      list.resize(kSynthMaxFunctions);
    }
    std::sort(list.begin(), list.end(), [](const Term& a, const Term& b) { return a.index < b.index; });
    max_f = std::max(max_f, uint32_t(list.size()));
  }

  // Drop dictionary entries no texel references (keeps dictionaries honest for inspect).
  for (size_t c = 0; c < C; ++c) {
    auto& dict = m.clusters[c].dictionary;
    std::vector<int> remap(dict.size(), -1);
    std::vector<char> used(dict.size(), 0);
    for (size_t t : members[c])
      for (const Term& e : terms[t]) used[size_t(e.index)] = 1;
    std::vector<BasisFunction> kept;
    for (size_t e = 0; e < dict.size(); ++e)
      if (used[e]) {
        remap[e] = int(kept.size());
        kept.push_back(dict[e]);
      }
    dict = kept;
    for (size_t t : members[c])
      for (Term& e : terms[t]) e.index = remap[size_t(e.index)];
  }

  m.max_functions = max_f;
  m.num_functions.assign(T, 0);
  m.function_index.assign(T * max_f, 0);
  m.weights.assign(T * max_f * 3, 0.0f);
  for (size_t t = 0; t < T; ++t) {
    m.num_functions[t] = uint8_t(terms[t].size());
    for (size_t j = 0; j < terms[t].size(); ++j) {
      m.function_index[t * max_f + j] = uint16_t(terms[t][j].index);
      for (int k = 0; k < 3; ++k) m.weights[(t * max_f + j) * 3 + k] = terms[t][j].w[k];
    }
  }

  // 5. Visibility of every texel along every slot direction.
  // Rows of texels are independent: two threads (run_tasks), the same values as one.
  std::vector<double> vis(T * S);
  std::vector<size_t> rows(static_cast<size_t>(res));
  std::iota(rows.begin(), rows.end(), size_t(0));
  run_tasks(rows, [&](size_t y) {
    for (int x = 0; x < res; ++x)
      for (size_t s = 0; s < S; ++s)
        vis[(y * size_t(res) + size_t(x)) * S + s] = visibility(g, x, int(y), m.slots[s], int(opt.supersample));
  });

  // 6. Residual per cluster. rho_j over slot pairs from the stored (float) parameters, so the
  // basis sum is exactly the one the renderer evaluates.
  const size_t SS = S * S, D = 3 * SS;
  m.pca_coef.assign(T * opt.npca, 0.0f);
  double total_var = 0, total_energy = 0;
  std::vector<double> captured(opt.npca, 0.0);
  // Clusters are independent: each task fits one and writes only its own PcaResult; the
  // largest go first so that two threads finish together. The sums below run in cluster order.
  std::vector<PcaResult> fits(C);
  std::vector<size_t> by_size(C);
  std::iota(by_size.begin(), by_size.end(), size_t(0));
  std::stable_sort(by_size.begin(), by_size.end(),
                   [&](size_t a, size_t b) { return members[a].size() > members[b].size(); });
  run_tasks(by_size, [&](size_t c) {
    const auto& dict = m.clusters[c].dictionary;
    std::vector<std::vector<double>> rho(dict.size(), std::vector<double>(SS));
    std::vector<char> diffuse(dict.size());
    for (size_t e = 0; e < dict.size(); ++e) {
      const BasisFunction& f = dict[e];
      const float4 kappa = make_float4(f.params[0], f.params[1], f.params[2], f.params[3]);
      const V3 n = v3(f.normal[0], f.normal[1], f.normal[2]);
      diffuse[e] = f.model == Model::Lambert || f.model == Model::OrenNayar;
      for (size_t i = 0; i < S; ++i)
        for (size_t o = 0; o < S; ++o) {
          const V3 wi = v3(m.slots[i][0], m.slots[i][1], m.slots[i][2]);
          const V3 wo = v3(m.slots[o][0], m.slots[o][1], m.slots[o][2]);
          rho[e][i * S + o] = basis_eval(uint(f.model), kappa, n, wi, wo);
        }
    }
    const auto& mem = members[c];
    std::vector<double> bsum(D);
    auto row = [&](size_t r, double* out) {
      const size_t t = mem[r];
      std::fill(bsum.begin(), bsum.end(), 0.0);
      double albedo[3] = {0, 0, 0};
      for (uint32_t j = 0; j < m.num_functions[t]; ++j) {
        const size_t e = m.function_index[t * max_f + j];
        for (int k = 0; k < 3; ++k) {
          const double w = m.weights[(t * max_f + j) * 3 + k];
          if (diffuse[e]) albedo[k] += w;
          double* b = bsum.data() + size_t(k) * SS;
          const double* p = rho[e].data();
          for (size_t q = 0; q < SS; ++q) b[q] += w * p[q];
        }
      }
      const double* v = vis.data() + t * S;
      for (int k = 0; k < 3; ++k) {
        const double ir = opt.interreflection ? kInterreflection * albedo[k] * albedo[k] / kPi : 0.0;
        for (size_t i = 0; i < S; ++i)
          for (size_t o = 0; o < S; ++o) {
            const size_t q = size_t(k) * SS + i * S + o;
            const double B = bsum[q];
            const double truth =
                v[i] * v[o] * B + ir * (1 - v[i]) * v[o] * std::max(0.0f, m.slots[i][2]);
            out[q] = truth - B;
          }
      }
    };
    fits[c] = pca_rows(mem.size(), D, row, opt.npca, opt.pca_sample_texels, uint64_t(opt.seed) * 1000003u + c);
  });
  for (size_t c = 0; c < C; ++c) {
    const auto& mem = members[c];
    const PcaResult& pr = fits[c];
    Cluster& cl = m.clusters[c];
    cl.residual_mean = pr.mean;
    cl.residual_basis = pr.basis;
    for (size_t r = 0; r < mem.size(); ++r)
      for (uint32_t i = 0; i < opt.npca; ++i) m.pca_coef[mem[r] * opt.npca + i] = pr.coef[r * opt.npca + i];
    total_var += pr.total_variance;
    for (uint32_t i = 0; i < opt.npca; ++i) captured[i] += pr.captured[i];
    // Energy of the residual (uncentred) and of the truth, for the metadata.
    double mean_e = 0;
    for (float x : pr.mean) mean_e += double(x) * x;
    total_energy += pr.total_variance + mem.size() * mean_e;
  }

  set_metadata(m, "synth.preset", def.name);
  set_metadata(m, "synth.description", def.description);
  set_metadata(m, "synth.seed", std::to_string(opt.seed));
  set_metadata(m, "synth.relief", fmtd(opt.relief));
  set_metadata(m, "synth.interreflection", opt.interreflection ? "1" : "0");
  {
    std::string names;
    for (const auto& n : def.class_names) names += (names.empty() ? "" : ",") + n;
    set_metadata(m, "synth.classes", names);
    std::string ck;
    for (size_t c = 0; c < C; ++c) {
      const int cls = cluster_key[c] / nbins, bin = cluster_key[c] % nbins;
      static const char* kBin[5] = {"flat", "+x", "+y", "-x", "-y"};
      ck += (c ? "," : "") + def.class_names[size_t(cls)] + "/" +
            (def.oriented[size_t(cls)] ? kBin[bin] : "all");
    }
    set_metadata(m, "synth.clusters", ck);
  }
  set_metadata(m, "pca.sample_texels", std::to_string(opt.pca_sample_texels));
  set_metadata(m, "pca.total_variance", fmtd(total_var));
  set_metadata(m, "residual.rms", fmtd(std::sqrt(total_energy / double(T * D))));
  double acc = 0;
  std::string cum;
  for (uint32_t i = 0; i < opt.npca; ++i) {
    acc += captured[i];
    cum += (i ? "," : "") + fmtd(total_var > 0 ? std::min(1.0, acc / total_var) : 1.0);
  }
  set_metadata(m, "pca.explained_variance", fmtd(total_var > 0 ? std::min(1.0, acc / total_var) : 1.0));
  if (opt.npca) set_metadata(m, "pca.explained_cumulative", cum);

  validate_material(m, ctx);
  return m;
}

}  // namespace spmmrt::spmm
