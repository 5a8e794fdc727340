/* Trigonometry without the library's general paths, for arguments whose range is known.
 *
 * sincos_quarter: sin and cos of an angle already in [-pi/4, pi/4], without argument reduction.
 *
 * PoCL's sin and cos (3.1) call an out-of-line Cody-Waite reduction, __pocl_argReductionS, on
 * every argument, whatever its size: about 60 instructions and a call per function. In the
 * megakernel that reduction alone was 6.6% of all samples of a render of the built-in Lambert
 * scene (`perf record -e cpu-clock`, session 16), all of it from the one sin / cos pair of the
 * cosine-hemisphere sampler. Callers that know their angle is small use this instead.
 *
 * Float builds (the device, the host float reference): Cephes' sinf / cosf minimax polynomials
 * for |x| <= pi/4 (S. L. Moshier): at most 0.7 ulp (sin) and 1.2 ulp (cos) from fp64
 * std::sin / std::cos on PoCL (tests/numerics/test_trig_numerics.cpp, bound 2 ulp). Double
 * builds call the library, so the fp64 reference of the kernel bodies stays exact. The branch
 * on sizeof(real) is a compile-time constant in both languages.
 *
 * atan2_upper: atan2(y, x) for y >= 0 (a polar angle from a non-negative sine). PoCL's atan2 is
 * an out-of-line call (_cl_atan2, 2.2% of all samples of a render of the built-in SPMM scene,
 * session 16) that handles every quadrant and special value. Float builds: Cephes' atanf on
 * [0, 1] (range reduced at tan(pi/8) to |t| <= tan(pi/8), degree-9 odd polynomial), then the
 * octant by selects: at most 2.9 ulp, 2.7e-7 rad, from fp64 std::atan2 (the same test, bound
 * 4 ulp); double builds call the library. */
#ifndef SPMMRT_COMMON_TRIG_H
#define SPMMRT_COMMON_TRIG_H

#include "../compat/compat.h"

SPMM_FN void sincos_quarter(real x, real* s, real* c) {
  if (sizeof(real) > 4) {
    *s = m_sin(x);
    *c = m_cos(x);
    return;
  }
  const real z = x * x;
  *s = x + x * z * ((real)-1.6666654611e-1 + z * ((real)8.3321608736e-3 + z * (real)-1.9515295891e-4));
  *c = (real)1 - (real)0.5 * z +
       z * z * ((real)4.166664568298827e-2 + z * ((real)-1.388731625493765e-3 + z * (real)2.443315711809948e-5));
}

SPMM_FN real atan2_upper(real y, real x) {
  if (sizeof(real) > 4) return m_atan2(y, x);
  const real ax = m_fabs(x);
  const real hi = m_fmax(y, ax), lo = m_fmin(y, ax);
  const real t = hi > (real)0 ? lo / hi : (real)0; /* in [0, 1] */
  const int big = t > (real)0.4142135623730950488;  /* tan(pi/8) */
  const real u = big ? (t - (real)1) / (t + (real)1) : t;
  const real z = u * u;
  real r = ((((real)8.05374449538e-2 * z - (real)1.38776856032e-1) * z + (real)1.99777106478e-1) * z -
            (real)3.33329491539e-1) * z * u + u;
  r = big ? r + SPMM_PI / (real)4 : r;
  r = y > ax ? SPMM_PI / (real)2 - r : r;
  return x < (real)0 ? SPMM_PI - r : r;
}

#endif
