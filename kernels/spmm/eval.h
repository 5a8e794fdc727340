/* Full SPMM BTF value, equation 1 of the model (Wu et al. 2011):
 *   BTF(t, wi, wo) = sum_{j < m_t} alpha_j^t rho_j(wi, wo) + eps(t, wi, wo)
 * following the data flow of Figure 2 of the OptiX SPMM paper (texel -> cluster id, number of
 * functions, function indexes, weights, dictionary entry; residual through slots.h).
 *
 * Split as the paper's section 5.3 proposes: everything that does not depend on the light
 * (texel lookups, cluster and function ids, PCA coefficients, view slot weights) is computed
 * once per shading point (SpmmTexel, SpmmView); spmm_eval_light is the per-light part.
 * Directions are unit vectors in the material tangent frame (z = normal); the BTF is 0 when
 * either is at or below the horizon. */
#ifndef SPMMRT_SPMM_EVAL_H
#define SPMMRT_SPMM_EVAL_H

#include "../brdf/brdf.h"
#include "residual.h"

#define SPMM_NPCA_ARR (SPMM_NPCA > 0 ? SPMM_NPCA : 1)

typedef struct SpmmTexel {
  uint texel;   /* y * width + x within the material */
  uint cluster; /* packed (remapped) cluster id */
  uint nfunc;   /* m_t */
  uint fn;      /* first entry of the texel in findex / weights */
  real coef[SPMM_NPCA_ARR]; /* coef_i(t), 0 beyond the packed npca */
} SpmmTexel;

typedef struct SpmmView {
  V3 wo;
  uint ids[3]; /* view slots and weights (only when the residual is evaluated) */
  real w[3];
} SpmmView;

/* Texel (x, y), x in [0, width), y in [0, height) from the top row; clamped. */
SPMM_FN SpmmTexel spmm_texel_at(SPMM_TABLES_PARAM, const DevSpmmDesc* d, uint x, uint y) {
  SpmmTexel t;
  x = m_imin(x, d->width - 1u);
  y = m_imin(y, d->height - 1u);
  t.texel = y * d->width + x;
  uint h = SPMM_FETCH_TEXEL(d->texel_base + t.texel);
  t.cluster = h & 0xffffu;
  t.nfunc = m_imin(h >> 16, d->max_functions);
  t.fn = d->fn_base + t.texel * d->max_functions;
  for (uint i = 0; i < (uint)SPMM_NPCA_ARR; ++i) t.coef[i] = (real)0;
#if SPMM_RESIDUAL
  for (uint q = 0; q < (uint)(SPMM_NPCA_ARR + 3) / 4u; ++q) {
    if (4u * q < d->npca && 4u * q < (uint)SPMM_NPCA) {
      float4 c = SPMM_FETCH_COEF(d->coef_base + t.texel * d->coef_stride + q);
      real cc[4];
      cc[0] = (real)c.x; cc[1] = (real)c.y; cc[2] = (real)c.z; cc[3] = (real)c.w;
      for (uint k = 0; k < 4u; ++k)
        if (4u * q + k < (uint)SPMM_NPCA_ARR && 4u * q + k < d->npca) t.coef[4u * q + k] = cc[k];
    }
  }
#endif
  return t;
}

/* Texture coordinates: (u, v) * uv_scale, wrapped (repeat), nearest texel; v = 0 is the top
 * row (glTF convention: (0, 0) is the image's upper-left corner). */
SPMM_FN SpmmTexel spmm_texel_uv(SPMM_TABLES_PARAM, const DevSpmmDesc* d, real u, real v, real uv_scale) {
  real su = u * uv_scale, sv = v * uv_scale;
  su -= m_floor(su);
  sv -= m_floor(sv);
  int x = (int)(su * (real)d->width), y = (int)(sv * (real)d->height);
  x = m_imin(m_imax(x, 0), (int)d->width - 1);
  y = m_imin(m_imax(y, 0), (int)d->height - 1);
  return spmm_texel_at(SPMM_TABLES, d, (uint)x, (uint)y);
}

/* View-dependent, light-independent part. `residual` = 0 skips the slot search. */
SPMM_FN SpmmView spmm_view(SPMM_TABLES_PARAM, const DevSpmmDesc* d, V3 wo, int residual) {
  SpmmView v;
  v.wo = wo;
  v.ids[0] = v.ids[1] = v.ids[2] = 0u;
  v.w[0] = v.w[1] = v.w[2] = (real)0;
#if SPMM_RESIDUAL
  if (residual && (d->flags & SPMM_DESC_RESIDUAL)) slot_weights(SPMM_TABLES, d, wo, v.ids, v.w);
#endif
  return v;
}

/* The stored data of basis term k of texel t: dictionary entry (kappa; rotated normal n, model
 * id) and weight alpha (rgb). */
SPMM_FN void spmm_basis_fetch(SPMM_TABLES_PARAM, const DevSpmmDesc* d, const SpmmTexel* t, uint k,
                              float4* kappa, V3* n, uint* model, V3* weight) {
  uint j = SPMM_FETCH_FINDEX(t->fn + k);
  *kappa = SPMM_FETCH_DICT(2u * (d->dict_base + j));
  float4 nm = SPMM_FETCH_DICT(2u * (d->dict_base + j) + 1u);
  float4 a = SPMM_FETCH_WEIGHTS(t->fn + k);
  *model = (uint)nm.w;
  *n = v3((real)nm.x, (real)nm.y, (real)nm.z);
  *weight = v3((real)a.x, (real)a.y, (real)a.z);
}

/* Basis term k of texel t: alpha_k (rgb) * rho_k(wi, wo). Reports the model id, the weight and
 * rho_k (for spmm eval's breakdown). */
SPMM_FN V3 spmm_basis_term(SPMM_TABLES_PARAM, const DevSpmmDesc* d, const SpmmTexel* t, uint k, V3 wi,
                           V3 wo, uint* model, V3* weight, real* rho) {
  float4 kappa;
  V3 n;
  spmm_basis_fetch(SPMM_TABLES, d, t, k, &kappa, &n, model, weight);
  *rho = basis_eval(*model, kappa, n, wi, wo);
  return v3_scale(*weight, *rho);
}

/* Sum of the basis terms (the "parametric SPMM" box of Figure 2). */
SPMM_FN V3 spmm_eval_basis(SPMM_TABLES_PARAM, const DevSpmmDesc* d, const SpmmTexel* t, V3 wi, V3 wo) {
  V3 acc = v3s((real)0);
  for (uint k = 0; k < t->nfunc; ++k) {
    uint model;
    V3 weight;
    real rho;
    acc = v3_add(acc, spmm_basis_term(SPMM_TABLES, d, t, k, wi, wo, &model, &weight, &rho));
  }
  return acc;
}

#if SPMM_RESIDUAL
/* The residual eps(t, wi, wo) of equation 1 for light direction wi (light slots + PCA sum). */
SPMM_FN V3 spmm_eval_residual(SPMM_TABLES_PARAM, const DevSpmmDesc* d, const SpmmTexel* t,
                              const SpmmView* v, V3 wi, uint npca) {
  uint lid[3];
  real lw[3];
  slot_weights(SPMM_TABLES, d, wi, lid, lw);
  return spmm_residual(SPMM_TABLES, d, t->cluster, lid, lw, v->ids, v->w, t->coef, npca);
}
#endif

/* Per-light part of equation 1: rgb BTF value for light direction wi. npca: PCA terms wanted
 * (clamped to the packed count and SPMM_NPCA); residual = 0 leaves the residual out. */
SPMM_FN V3 spmm_eval_light(SPMM_TABLES_PARAM, const DevSpmmDesc* d, const SpmmTexel* t,
                           const SpmmView* v, V3 wi, uint npca, int residual) {
  if (wi.z <= (real)0 || v->wo.z <= (real)0) return v3s((real)0);
  V3 f = spmm_eval_basis(SPMM_TABLES, d, t, wi, v->wo);
#if SPMM_RESIDUAL
  if (residual && (d->flags & SPMM_DESC_RESIDUAL)) f = v3_add(f, spmm_eval_residual(SPMM_TABLES, d, t, v, wi, npca));
#endif
  return f;
}

/* Convenience: one (uv, wi, wo) evaluation. */
SPMM_FN V3 spmm_eval(SPMM_TABLES_PARAM, const DevSpmmDesc* d, real u, real v, real uv_scale, V3 wi,
                     V3 wo, uint npca, int residual) {
  SpmmTexel t = spmm_texel_uv(SPMM_TABLES, d, u, v, uv_scale);
  SpmmView view = spmm_view(SPMM_TABLES, d, wo, residual);
  return spmm_eval_light(SPMM_TABLES, d, &t, &view, wi, npca, residual);
}

#endif
