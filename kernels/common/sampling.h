/* Sampling routines with their pdfs. */
#ifndef SPMMRT_COMMON_SAMPLING_H
#define SPMMRT_COMMON_SAMPLING_H

#include "trig.h"
#include "vec.h"

/* Cosine-weighted hemisphere around +z (Malley's method, concentric disk of Shirley & Chiu
 * 1997); pdf = z / pi. The disk angle is pi/4 t with t in [-1, 1] in the wedges |a| > |b|;
 * in the others it is pi/2 - pi/4 t, whose cos and sin are the sin and cos of pi/4 t. So the
 * angle passed to sin and cos stays in [-pi/4, pi/4] (trig.h, no argument reduction). */
SPMM_FN V3 sample_cosine_hemisphere(real u1, real u2) {
  real a = (real)2 * u1 - (real)1, b = (real)2 * u2 - (real)1;
  if (a == (real)0 && b == (real)0) return v3((real)0, (real)0, (real)1);
  const int wide = a * a > b * b;
  const real r = wide ? a : b;
  real s, c;
  sincos_quarter((SPMM_PI / (real)4) * (wide ? b / a : a / b), &s, &c);
  real x = r * (wide ? c : s), y = r * (wide ? s : c);
  real z2 = (real)1 - x * x - y * y;
  return v3(x, y, m_sqrt(m_fmax(z2, (real)0)));
}

/* Uniform point on a triangle p0 + b1 e1 + b2 e2 (square-root parameterization, pbrt-v3
 * UniformSampleTriangle): returns (b1, b2); pdf = 1 / area. */
SPMM_FN V2 sample_triangle_uniform(real u1, real u2) {
  real s = m_sqrt(u1);
  return v2((real)1 - s, u2 * s);
}

#endif
