// The host float build of common/trig.h and common/sampling.h (SPMM_REAL=float in this
// translation unit), for test_trig_numerics.cpp, whose own build is fp64.
#include "common/sampling.h"
#include "trig_float.h"

static_assert(sizeof(real) == 4, "float build");

namespace trigf {
void sincos_q(float x, float* s, float* c) { sincos_quarter(x, s, c); }
float atan2_u(float y, float x) { return atan2_upper(y, x); }
void cosine_hemisphere(float u1, float u2, float out[3]) {
  V3 d = sample_cosine_hemisphere(u1, u2);
  out[0] = d.x;
  out[1] = d.y;
  out[2] = d.z;
}
}  // namespace trigf
