// Small-range trigonometry (kernels/common/trig.h) and the cosine-hemisphere sampler built on it
// (kernels/common/sampling.h), float on PoCL and in the host float build against fp64:
//  - sincos_quarter on [-pi/4, pi/4] against std::sin / std::cos in double, in ulps;
//  - atan2_upper (y >= 0) against std::atan2 in double, in radians and ulps;
//  - sample_cosine_hemisphere against the textbook Shirley-Chiu concentric mapping written here
//    in double (angle pi/2 - pi/4 a/b in the second wedge, library cos and sin: the form the
//    kernels had before session 16), its cosine-weighted moments (E z = 2/3, E z^2 = 1/2,
//    E x^2 = E y^2 = 1/4, E x = E y = 0) and the uniformity of its disk points over 4 rings x
//    8 sectors of equal area, on a stratified 512 x 512 grid of sample pairs (the grid's own
//    discretization puts the exact mapping's counts within 1.1% of equal; x and y compared
//    directly, z as z^2, since sqrt(1 - r^2) is ill-conditioned at the rim).
// This translation unit is the fp64 build (SPMM_REAL=double: library sin, cos, atan2).
#define SPMM_REAL double
#include <gtest/gtest.h>

#include <cfloat>
#include <random>

#include "common/sampling.h"
#include "num_util.h"
#include "trig_float.h"

using namespace numtest;
static_assert(sizeof(real) == 8, "fp64 reference build");

namespace {

const double kPi = 3.14159265358979323846;

// Units in the last place of float at the magnitude of d (the spacing of floats around d).
double ulp_f(double d) {
  const double a = std::max(std::fabs(d), double(FLT_MIN));
  int e;
  std::frexp(a, &e);  // a = m 2^e, m in [0.5, 1)
  return std::ldexp(1.0, e - 24);
}

struct DeviceOut {
  std::vector<cl_float4> trig, dir;
};

DeviceOut run_device(const std::vector<float>& angle, const std::vector<cl_float2>& yx,
                     const std::vector<cl_float2>& u) {
  Cl& c = cl_env();
  const size_t n = angle.size();
  cl::Buffer ba = upload(angle), by = upload(yx), bu = upload(u);
  cl::Buffer bt(c.ctx, CL_MEM_WRITE_ONLY, sizeof(cl_float4) * n), bd(c.ctx, CL_MEM_WRITE_ONLY, sizeof(cl_float4) * n);
  cl::Kernel k(c.prog, "num_trig");
  set_args(k, ba, by, bu, bt, bd, cl_uint(n));
  c.q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(n));
  return {download<cl_float4>(bt, n), download<cl_float4>(bd, n)};
}

// The concentric mapping as published (Shirley & Chiu 1997), in double.
void concentric_ref(double u1, double u2, double out[3]) {
  const double a = 2 * u1 - 1, b = 2 * u2 - 1;
  if (a == 0 && b == 0) {
    out[0] = out[1] = 0;
    out[2] = 1;
    return;
  }
  double r, phi;
  if (a * a > b * b) {
    r = a;
    phi = (kPi / 4) * (b / a);
  } else {
    r = b;
    phi = kPi / 2 - (kPi / 4) * (a / b);
  }
  out[0] = r * std::cos(phi);
  out[1] = r * std::sin(phi);
  out[2] = std::sqrt(std::max(0.0, 1 - out[0] * out[0] - out[1] * out[1]));
}

TEST(TrigNumerics, SinCosQuarterWithinTwoUlpOfFp64) {
  if (!cl_env().ok) GTEST_SKIP() << cl_env().why;
  std::vector<float> angle;
  const float q = float(kPi / 4);
  const int m = 200000;
  for (int i = 0; i <= m; ++i) angle.push_back(-q + 2 * q * float(i) / float(m));
  for (float x : {0.0f, -0.0f, 1e-30f, -1e-20f, 1e-7f, 1e-4f, q, -q, std::nextafter(q, 0.0f), FLT_MIN})
    angle.push_back(x);
  std::vector<cl_float2> yx(angle.size(), cl_float2{{0.f, 1.f}}), u(angle.size(), cl_float2{{0.5f, 0.5f}});
  const DeviceOut dev = run_device(angle, yx, u);
  double dev_s = 0, dev_c = 0, host_s = 0, host_c = 0;
  for (size_t i = 0; i < angle.size(); ++i) {
    const double x = angle[i], rs = std::sin(x), rc = std::cos(x);
    float hs, hc;
    trigf::sincos_q(angle[i], &hs, &hc);
    dev_s = std::max(dev_s, std::fabs(dev.trig[i].s[0] - rs) / ulp_f(rs));
    dev_c = std::max(dev_c, std::fabs(dev.trig[i].s[1] - rc) / ulp_f(rc));
    host_s = std::max(host_s, std::fabs(hs - rs) / ulp_f(rs));
    host_c = std::max(host_c, std::fabs(hc - rc) / ulp_f(rc));
    // fp64 build: the library.
    real ds, dc;
    sincos_quarter(x, &ds, &dc);
    ASSERT_EQ(ds, rs);
    ASSERT_EQ(dc, rc);
  }
  print_row("T1", "sincos_quarter sin, max ulp (device / host float)", fmt("%.2f", dev_s) + " / " + fmt("%.2f", host_s),
            "<= 2", dev_s <= 2 && host_s <= 2);
  print_row("T2", "sincos_quarter cos, max ulp (device / host float)", fmt("%.2f", dev_c) + " / " + fmt("%.2f", host_c),
            "<= 2", dev_c <= 2 && host_c <= 2);
  EXPECT_LE(dev_s, 2.0);
  EXPECT_LE(dev_c, 2.0);
  EXPECT_LE(host_s, 2.0);
  EXPECT_LE(host_c, 2.0);
}

TEST(TrigNumerics, Atan2UpperAgainstFp64) {
  if (!cl_env().ok) GTEST_SKIP() << cl_env().why;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> e(-30.0, 30.0), sgn(-1.0, 1.0);
  std::vector<cl_float2> yx;
  for (int i = 0; i < 200000; ++i) {
    // Magnitudes over 2^-30 .. 2^30 each, and a uniform unit-square half: every octant and ratio.
    if (i % 2) {
      yx.push_back(cl_float2{{float(std::exp2(e(rng))), float(std::copysign(std::exp2(e(rng)), sgn(rng)))}});
    } else {
      yx.push_back(cl_float2{{float(std::fabs(sgn(rng))), float(sgn(rng))}});
    }
  }
  const float t8 = 0.41421356f;  // the reduction's switch point tan(pi/8)
  for (auto p : {std::pair<float, float>{0.f, 0.f}, {0.f, 1.f}, {1.f, 0.f}, {0.f, -1.f}, {1.f, 1.f}, {1.f, -1.f},
                 {1e-30f, 1.f}, {1.f, 1e-30f}, {1.f, -1e-30f}, {t8, 1.f}, {std::nextafter(t8, 1.f), 1.f},
                 {1.f, t8}, {FLT_MIN, FLT_MIN}, {3e38f, 1.f}})
    yx.push_back(cl_float2{{p.first, p.second}});
  std::vector<float> angle(yx.size(), 0.f);
  std::vector<cl_float2> u(yx.size(), cl_float2{{0.5f, 0.5f}});
  const DeviceOut dev = run_device(angle, yx, u);
  double dev_abs = 0, dev_ulp = 0, host_abs = 0, host_ulp = 0;
  for (size_t i = 0; i < yx.size(); ++i) {
    const double y = yx[i].s[0], x = yx[i].s[1], r = std::atan2(y, x);
    const double h = trigf::atan2_u(yx[i].s[0], yx[i].s[1]), d = dev.trig[i].s[2];
    ASSERT_TRUE(std::isfinite(d)) << "y " << y << " x " << x;
    dev_abs = std::max(dev_abs, std::fabs(d - r));
    host_abs = std::max(host_abs, std::fabs(h - r));
    dev_ulp = std::max(dev_ulp, std::fabs(d - r) / ulp_f(r));
    host_ulp = std::max(host_ulp, std::fabs(h - r) / ulp_f(r));
    ASSERT_EQ(atan2_upper(y, x), r);  // fp64 build: the library
  }
  print_row("T3", "atan2_upper, max abs error rad (device / host float)",
            fmt("%.2e", dev_abs) + " / " + fmt("%.2e", host_abs), "<= 4e-7", dev_abs <= 4e-7 && host_abs <= 4e-7);
  print_row("T4", "atan2_upper, max ulp (device / host float)", fmt("%.2f", dev_ulp) + " / " + fmt("%.2f", host_ulp),
            "<= 4", dev_ulp <= 4 && host_ulp <= 4);
  EXPECT_LE(dev_abs, 4e-7);
  EXPECT_LE(host_abs, 4e-7);
  EXPECT_LE(dev_ulp, 4.0);
  EXPECT_LE(host_ulp, 4.0);
}

TEST(TrigNumerics, CosineHemisphereSamplerAgainstConcentricMappingAndMoments) {
  if (!cl_env().ok) GTEST_SKIP() << cl_env().why;
  const int g = 512;
  std::vector<cl_float2> u;
  for (int j = 0; j < g; ++j)
    for (int i = 0; i < g; ++i) u.push_back(cl_float2{{(float(i) + 0.5f) / float(g), (float(j) + 0.5f) / float(g)}});
  // Wedge boundaries (|a| = |b|), the centre and the corners.
  for (auto p : {std::pair<float, float>{0.5f, 0.5f}, {0.f, 0.f}, {1.f, 1.f}, {0.f, 1.f}, {1.f, 0.f}, {0.75f, 0.75f},
                 {0.25f, 0.75f}, {0.5f, 0.f}, {0.f, 0.5f}})
    u.push_back(cl_float2{{p.first, p.second}});
  std::vector<float> angle(u.size(), 0.f);
  std::vector<cl_float2> yx(u.size(), cl_float2{{0.f, 1.f}});
  const DeviceOut dev = run_device(angle, yx, u);
  double dev_err = 0, host_err = 0, fp64_err = 0, len_err = 0;
  double mz = 0, mz2 = 0, mx = 0, my = 0, mx2 = 0, my2 = 0;
  const int rings = 4, sectors = 8;
  std::vector<int> cells(rings * sectors, 0);
  for (size_t i = 0; i < u.size(); ++i) {
    double ref[3], hd[3];
    float hf[3];
    concentric_ref(u[i].s[0], u[i].s[1], ref);
    trigf::cosine_hemisphere(u[i].s[0], u[i].s[1], hf);
    V3 d64 = sample_cosine_hemisphere(u[i].s[0], u[i].s[1]);
    hd[0] = d64.x;
    hd[1] = d64.y;
    hd[2] = d64.z;
    const cl_float4& dv = dev.dir[i];
    for (int k = 0; k < 2; ++k) {
      dev_err = std::max(dev_err, std::fabs(dv.s[k] - ref[k]));
      host_err = std::max(host_err, std::fabs(hf[k] - ref[k]));
      fp64_err = std::max(fp64_err, std::fabs(hd[k] - ref[k]));
    }
    // z = sqrt(1 - x^2 - y^2) is ill-conditioned at the rim (dz = d(r^2) / 2z): compared as z^2.
    const double rz2 = ref[2] * ref[2];
    dev_err = std::max(dev_err, std::fabs(double(dv.s[2]) * dv.s[2] - rz2));
    host_err = std::max(host_err, std::fabs(double(hf[2]) * hf[2] - rz2));
    fp64_err = std::max(fp64_err, std::fabs(hd[2] - ref[2]));
    ASSERT_GE(dv.s[2], 0.0f);
    len_err = std::max(len_err, std::fabs(std::sqrt(double(dv.s[0]) * dv.s[0] + double(dv.s[1]) * dv.s[1] +
                                                    double(dv.s[2]) * dv.s[2]) - 1.0));
    if (i >= size_t(g) * g) continue;  // moments and cells over the stratified grid only
    const double x = dv.s[0], y = dv.s[1], z = dv.s[2];
    mx += x, my += y, mz += z, mx2 += x * x, my2 += y * y, mz2 += z * z;
    const double r2 = x * x + y * y, ph = std::atan2(y, x) + kPi;  // (0, 2 pi]
    const int ring = std::min(rings - 1, int(r2 * rings)), sec = std::min(sectors - 1, int(ph / (2 * kPi) * sectors));
    ++cells[ring * sectors + sec];
  }
  const double n = double(g) * g;
  mx /= n, my /= n, mz /= n, mx2 /= n, my2 /= n, mz2 /= n;
  const double expect = n / (rings * sectors);
  double cell_dev = 0;
  for (int c : cells) cell_dev = std::max(cell_dev, std::fabs(c - expect) / expect);
  double mom = std::max({std::fabs(mz - 2.0 / 3), std::fabs(mz2 - 0.5), std::fabs(mx2 - 0.25), std::fabs(my2 - 0.25),
                         std::fabs(mx), std::fabs(my)});
  print_row("T5", "cosine hemisphere vs concentric mapping, max abs (device / host float / fp64)",
            fmt("%.2e", dev_err) + " / " + fmt("%.2e", host_err) + " / " + fmt("%.2e", fp64_err), "<= 1e-6 / 1e-6 / 1e-14",
            dev_err <= 1e-6 && host_err <= 1e-6 && fp64_err <= 1e-14);
  print_row("T6", "cosine hemisphere, max |moment - closed form| (device)", fmt("%.2e", mom), "<= 1e-4", mom <= 1e-4);
  print_row("T7", "cosine hemisphere, max cell count deviation, 4 x 8 equal-area cells", fmt("%.4f", cell_dev),
            "<= 0.02", cell_dev <= 0.02);
  EXPECT_LE(dev_err, 1e-6);
  EXPECT_LE(host_err, 1e-6);
  EXPECT_LE(fp64_err, 1e-14);
  EXPECT_LE(len_err, 1e-6);
  EXPECT_LE(mom, 1e-4);
  EXPECT_LE(cell_dev, 0.02);
}

}  // namespace
