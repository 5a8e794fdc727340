// Entry points of the host float build of common/trig.h and common/sampling.h (trig_float.cpp).
#pragma once

namespace trigf {
void sincos_q(float x, float* s, float* c);
float atan2_u(float y, float x);
void cosine_hemisphere(float u1, float u2, float out[3]);
}  // namespace trigf
