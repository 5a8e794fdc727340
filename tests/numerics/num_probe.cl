/* Test-only kernels of the numerics suite (tests/numerics): the kernel body headers compiled as
 * OpenCL C 1.2 by PoCL, evaluated on batches that the host compares with its fp64 build of the
 * same headers. Thin entry points only: every formula is in kernels/brdf/*.h and kernels/spmm/*.h.
 * Built with -cl-std=CL1.2 -I <repo>/kernels and without fast-math flags (docs/BRDF.md). */
#include "spmm/eval.h"

/* One model and parameter set over n direction pairs (the 1e6-pair runs): f in the basis frame
 * and rho through the basis rotation with normal nrm[i]. */
__kernel void num_brdf_uniform(uint model, float4 kappa, __global const float4* wi,
                               __global const float4* wo, __global const float4* nrm,
                               __global float* out_local, __global float* out_basis, uint n) {
  uint i = (uint)get_global_id(0);
  if (i >= n) return;
  V3 a = v3_from_f4(wi[i]);
  V3 b = v3_from_f4(wo[i]);
  out_local[i] = (float)brdf_eval(model, kappa, a, b);
  out_basis[i] = (float)basis_eval(model, kappa, v3_from_f4(nrm[i]), a, b);
}

/* Per-item model and parameters (the explicit case table). */
__kernel void num_brdf_items(__global const uint* model, __global const float4* kappa,
                             __global const float4* wi, __global const float4* wo,
                             __global const float4* nrm, __global float* out_local,
                             __global float* out_basis, uint n) {
  uint i = (uint)get_global_id(0);
  if (i >= n) return;
  V3 a = v3_from_f4(wi[i]);
  V3 b = v3_from_f4(wo[i]);
  out_local[i] = (float)brdf_eval(model[i], kappa[i], a, b);
  out_basis[i] = (float)basis_eval(model[i], kappa[i], v3_from_f4(nrm[i]), a, b);
}

/* SPMM BTF (eval.h): query i = q[3i] (material, u, v, uv_scale), q[3i+1] wi, q[3i+2] wo. */
__kernel void num_spmm(__global const DevSpmmDesc* descs, SPMM_KERNEL_PARAMS,
                       __global const float4* q, uint nq, uint npca, int residual,
                       __global float4* out) {
  SPMM_TABLES_INIT
  uint i = (uint)get_global_id(0);
  if (i >= nq) return;
  float4 q0 = q[3u * i], a = q[3u * i + 1u], b = q[3u * i + 2u];
  DevSpmmDesc d = descs[(uint)q0.x];
  V3 f = spmm_eval(SPMM_TABLES, &d, q0.y, q0.z, q0.w, v3_from_f4(a), v3_from_f4(b), npca, residual);
  out[i] = (float4)(f.x, f.y, f.z, 0.0f);
}

/* Small-range trigonometry (common/trig.h) and the cosine-hemisphere sampler that uses it
 * (common/sampling.h): out[i] = (sin, cos) of angle[i] (|angle| <= pi/4), atan2_upper of the
 * pair yx[i], and the direction for the sample pair u[i]. */
#include "common/sampling.h"
__kernel void num_trig(__global const float* angle, __global const float2* yx, __global const float2* u,
                       __global float4* trig, __global float4* dir, uint n) {
  uint i = (uint)get_global_id(0);
  if (i >= n) return;
  real s, c;
  sincos_quarter(angle[i], &s, &c);
  trig[i] = (float4)(s, c, atan2_upper(yx[i].x, yx[i].y), 0.0f);
  V3 d = sample_cosine_hemisphere(u[i].x, u[i].y);
  dir[i] = (float4)(d.x, d.y, d.z, 0.0f);
}
