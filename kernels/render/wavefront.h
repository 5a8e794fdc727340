/* Wavefront pipeline: the stages of pipeline.h as separate kernels with queues in between
 * (Laine, Karras and Aila 2013, "Megakernels considered harmful"), so that each kernel runs
 * one kind of work in uniform control flow and its device time can be measured on its own.
 *
 * One frame, per bounce depth (the host drives the loop, host/render/wavefront.cpp):
 *   wf_generate     primary rays -> path queue                          (once per frame)
 *   wf_intersect    path queue -> hits                                  ray tracing
 *   wf_shade        hits -> emission, mirror paths (next path queue), shading records and
 *                   light/AO queries (compacted by atomic append); Lambertian f here
 *   wf_spmm_texel   SPMM shading records -> texel, cluster, function ids, PCA coefficients
 *   wf_spmm_expand  SPMM queries -> (query, term) pairs, one queue per basis model
 *   wf_basis_<M>    one kernel per basis model M: every pair of that model, no branch on
 *                   the model (uniform control flow; PoCL 3.1 still does not vectorize it
 *                   across work-items, see docs/ARCHITECTURE.md)
 *   wf_spmm_view    SPMM shading records -> view-direction slot weights  (residual)
 *   wf_residual     SPMM queries -> light slot weights + PCA residual      (residual)
 *   wf_spmm_sum     SPMM queries -> f = sum of the terms + residual (the megakernel's order)
 *   wf_occlusion    queries with f != 0 -> visibility                    ray tracing
 *   wf_accumulate   visible queries -> accumulation planes
 * Every value is computed by the same stage functions as the megakernel, in the same order,
 * so both pipelines give the same image up to the compiler's floating-point contraction
 * (tests/render/test_render_wavefront.cpp). Per (pixel, plane) there is at most one query per
 * depth, so accumulation needs no atomics.
 *
 * Records are stored as float4/uint4 so that the host can size them without the device's
 * real type; every record is written by one stage and read by later ones only. */
#ifndef SPMMRT_RENDER_WAVEFRONT_H
#define SPMMRT_RENDER_WAVEFRONT_H

#include "pipeline.h"

/* Queue counters (one uint each in the counter buffer). */
#define WFC_PATHS 0u      /* next bounce's paths */
#define WFC_QUERIES 1u    /* light + AO queries */
#define WFC_SHADES 2u     /* shading records */
#define WFC_SPMM_SHADE 3u /* SPMM shading records (indices into the shading records) */
#define WFC_SPMM_QUERY 4u /* SPMM queries (indices into the query array) */
#define WFC_SPEC 5u       /* mirror continuations (ray statistics, whole frame) */
#define WFC_SHADOW_RAYS 6u /* shadow rays traced (whole frame) */
#define WFC_AO_RAYS 7u     /* AO rays traced (whole frame) */
#define WFC_PAIRS 8u      /* + model id: (query, term) pairs of that basis model */
#define WFC_WORDS 16u

/* Query flags */
#define WFQ_AO 1u
#define WFQ_SPMM 2u
#define WFQ_TRACED 4u
#define WFQ_VISIBLE 8u

/* A path: the ray to trace at this depth, its throughput and its pixel. */
typedef struct WfPath {
  float4 o;  /* xyz origin, w = tmin */
  float4 d;  /* xyz direction, w = tmax */
  float4 tp; /* throughput (rgb), w unused */
  uint4 id;  /* x = pixel */
} WfPath;

/* A shading point that sent queries. */
typedef struct WfShade {
  float4 wo;  /* wo in the shading frame; w = as_float(SPMM record index) */
  float4 tp;  /* throughput; w = as_float(pixel) */
  float4 uv;  /* x, y = texture coordinates; z = SPMM uv scale; w = as_float(SPMM descriptor) */
} WfShade;

/* A light or AO query: the shadow ray, the light direction in the shading frame, the
 * geometric weight and (after the material stages) f_r cos. */
typedef struct WfQuery {
  float4 o;  /* xyz origin, w = tmax */
  float4 d;  /* xyz direction, w = weight (1/d^2, A cos_l / d^2, pi / cos_s for AO) */
  float4 wi; /* xyz light direction in the shading frame */
  float4 f;  /* f_r cos (rgb) */
  uint4 id;  /* x = shade record, y = plane, z = WFQ_* flags */
} WfQuery;

/* SPMM light-independent state of one shading record (SpmmTexel + SpmmView). */
typedef struct WfSpmmRec {
  uint4 tex;      /* texel, cluster, nfunc, fn */
  float4 coef[2]; /* PCA coefficients 0..7 */
  float4 wo;      /* wo in the shading frame */
  uint4 vid;      /* view slot ids; w = descriptor index */
  float4 vw;      /* view slot weights */
} WfSpmmRec;

SPMM_FN Ray wf_path_ray(WfPath p) {
  return ray_make(v3_from_f4(p.o), v3_from_f4(p.d), (real)p.o.w, (real)p.d.w);
}

SPMM_FN WfPath wf_make_path(Ray r, V3 tp, uint pixel) {
  WfPath p;
  p.o = f4_from_v3(r.o, (float)r.tmin);
  p.d = f4_from_v3(r.d, (float)r.tmax);
  p.tp = f4_from_v3(tp, 0.0f);
  p.id = make_uint4(pixel, 0u, 0u, 0u);
  return p;
}

SPMM_FN float4 wf_pack_hit(Hit h) { return make_float4((float)h.t, (float)h.u, (float)h.v, m_as_float(h.prim)); }
SPMM_FN Hit wf_unpack_hit(float4 v) {
  Hit h;
  h.t = (real)v.x;
  h.u = (real)v.y;
  h.v = (real)v.z;
  h.prim = m_as_uint(v.w);
  return h;
}

SPMM_FN RngKey wf_key(DevFrame fr, uint pixel) {
  RngKey key;
  key.pixel = pixel;
  key.frame = fr.frame;
  key.seed = fr.seed;
  return key;
}

/* ---------------------------------------------------------------- generate, intersect */

SPMM_FN WfPath wf_stage_generate(DevCamera cam, DevFrame fr, uint pixel) {
  Ray r = stage_generate(cam, pixel % fr.width, pixel / fr.width, fr.width, fr.height, wf_key(fr, pixel));
  return wf_make_path(r, v3s((real)1), pixel);
}

SPMM_FN float4 wf_stage_intersect(const SceneBuffers* s, WfPath p, SPMM_GLOBAL uint* status) {
  Hit h;
  int traced = bvh_trace_closest(s->bvh_nodes, s->bvh_tris, wf_path_ray(p), &h);
  if (traced & BVH_STACK_OVERFLOW) status_count(status, STATUS_STACK_OVERFLOW);
  if (!(traced & 1)) h.prim = HIT_NONE;
  return wf_pack_hit(h);
}

/* ---------------------------------------------------------------- shade */

/* Everything one path's shade step emits, in private memory until the kernel has reserved
 * queue space for its whole work-group (one global atomic per queue and work-group: per-item
 * atomics made the shade stage 4x slower on PoCL). WF_QMAX bounds the queries of one
 * shading point: lights + AO (the host defines it from the scene). */
#ifndef WF_QMAX
#define WF_QMAX 64
#endif
typedef struct WfShadeOut {
  int has_path;  /* a mirror continuation */
  int has_shade; /* a shading record (its queries follow) */
  int is_spmm;   /* the shading record and all its queries are SPMM ones */
  uint nq;
  WfPath next;
  WfShade sh;
  WfQuery q[WF_QMAX];
} WfShadeOut;

SPMM_FN void wf_add_query(WfShadeOut* o, uint plane, uint flags, Ray r, real weight, V3 wl, V3 f) {
  if (o->nq >= (uint)WF_QMAX) return; /* cannot happen: the host sizes WF_QMAX */
  WfQuery qq;
  qq.o = f4_from_v3(r.o, (float)r.tmax);
  qq.d = f4_from_v3(r.d, (float)weight);
  qq.wi = f4_from_v3(wl, 0.0f);
  qq.f = f4_from_v3(f, 0.0f);
  qq.id = make_uint4(0u, plane, flags, 0u); /* x (shading record) is set when written */
  o->q[o->nq++] = qq;
}

/* Queues what one light direction needs: nothing when f is 0 at the horizon (as
 * stage_material_eval returns 0 there), f now for Lambertian materials, a pending SPMM query
 * otherwise. */
SPMM_FN void wf_queue_light(WfShadeOut* o, const ShadeCtx* c, uint plane, uint flags, Ray r, real weight, V3 wi) {
  V3 wl = frame_to_local(c->frame, wi);
  if (wl.z <= (real)0 || c->wo_local.z <= (real)0) return;
  if (c->is_spmm) {
    wf_add_query(o, plane, flags | WFQ_SPMM, r, weight, wl, v3s((real)0));
    return;
  }
  V3 f = stage_plain_eval(c, wl);
  /* the megakernel skips a light whose f is 0 before tracing; AO is traced first there, but
     an unoccluded AO ray with f = 0 adds nothing either */
  if (f.x == (real)0 && f.y == (real)0 && f.z == (real)0) return;
  wf_add_query(o, plane, flags, r, weight, wl, f);
}

/* One hit path at bounce `depth`: the body of render_pixel's loop with its light loop turned
 * into queries. Emission is accumulated here (one path per pixel: no race). */
SPMM_FN void wf_stage_shade(const SceneBuffers* s, DevFrame fr, uint depth, WfPath p, float4 hv,
                            SPMM_GLOBAL float4* sum, SPMM_GLOBAL float4* comp, SPMM_GLOBAL uint* status,
                            WfShadeOut* o) {
  o->has_path = o->has_shade = o->is_spmm = 0;
  o->nq = 0u;
  Hit hit = wf_unpack_hit(hv);
  if (hit.prim == HIT_NONE) return;
  uint pixel = p.id.x;
  uint num_pixels = fr.width * fr.height;
  Ray ray = wf_path_ray(p);
  V3 throughput = v3_from_f4(p.tp);
  SurfacePoint sp = stage_surface(s, ray, hit);
  DevMaterial m = s->materials[sp.material];
  if ((m.flags & MAT_EMISSIVE) != 0u && m.light >= 0 && sp.front)
    accumulate_guarded(sum, comp, status, num_pixels, (uint)m.light, pixel, throughput);
#if HAS_MIRROR
  if ((m.flags & MAT_MIRROR) != 0u) {
    if (depth == fr.max_depth) return;
    o->has_path = 1;
    o->next = wf_make_path(stage_mirror_ray(ray, sp), v3_mul(throughput, v3_from_f4(m.base_color)), pixel);
    return;
  }
#endif
  if ((m.flags & MAT_EMISSIVE) != 0u) return;
  ShadeCtx ctx = stage_material_frame(s, m, sp, v3_neg(ray.d));
  if (ctx.wo_local.z <= (real)0) return; /* every f is 0 below the view horizon */
  RngKey key = wf_key(fr, pixel);
  for (uint k = 0u; k < fr.num_lights; ++k) {
    LightSample ls = stage_sample_light(s, k, sp, key, DIM_LIGHT_BASE + 4u * (depth * fr.num_lights + k),
                                        (real)fr.scene_scale);
    if (ls.valid) wf_queue_light(o, &ctx, k, 0u, ls.shadow, ls.weight, ls.wi);
  }
#if HAS_AO
  if ((fr.flags & FRAME_AO) != 0u) {
    Ray ar;
    real aw;
    if (stage_sample_ao(sp, key, fr, &ar, &aw)) wf_queue_light(o, &ctx, fr.num_planes - 1u, WFQ_AO, ar, aw, ar.d);
  }
#endif
  if (o->nq == 0u) return;
  o->has_shade = 1;
  o->sh.wo = f4_from_v3(ctx.wo_local, 0.0f);
  o->sh.tp = f4_from_v3(throughput, m_as_float(pixel));
  o->sh.uv = make_float4((float)sp.uv.x, (float)sp.uv.y, 0.0f, 0.0f);
#if HAS_SPMM
  if (ctx.is_spmm) {
    o->is_spmm = 1;
    o->sh.uv.z = m.spmm_uv_scale;
    o->sh.uv.w = m_as_float((uint)m.spmm);
  }
#endif
}

/* Queue outputs of the shade stage. */
typedef struct WfQueues {
  SPMM_GLOBAL WfPath* next_paths;
  SPMM_GLOBAL WfShade* shades;
  SPMM_GLOBAL WfQuery* queries;
  SPMM_GLOBAL uint* spmm_shades;  /* shading record indices of SPMM shading points */
  SPMM_GLOBAL uint* spmm_queries; /* query indices of SPMM queries */
} WfQueues;

/* Writes o at the reserved slots: path, shading record, SPMM record, first query. */
SPMM_FN void wf_shade_write(const WfShadeOut* o, const WfQueues* q, uint path_slot, uint shade_slot,
                            uint spmm_slot, uint query_slot, uint spmm_query_slot) {
  if (o->has_path) q->next_paths[path_slot] = o->next;
  if (!o->has_shade) return;
  WfShade sh = o->sh;
  if (o->is_spmm) {
    sh.wo.w = m_as_float(spmm_slot);
    q->spmm_shades[spmm_slot] = shade_slot;
  }
  q->shades[shade_slot] = sh;
  for (uint k = 0u; k < o->nq; ++k) {
    WfQuery qq = o->q[k];
    qq.id.x = shade_slot;
    q->queries[query_slot + k] = qq;
    if (o->is_spmm) q->spmm_queries[spmm_query_slot + k] = query_slot + k;
  }
}

/* ---------------------------------------------------------------- SPMM stages */
#if HAS_SPMM

SPMM_FN SpmmTexel wf_rec_texel(WfSpmmRec r) {
  SpmmTexel t;
  t.texel = r.tex.x;
  t.cluster = r.tex.y;
  t.nfunc = r.tex.z;
  t.fn = r.tex.w;
  float c[8];
  c[0] = r.coef[0].x; c[1] = r.coef[0].y; c[2] = r.coef[0].z; c[3] = r.coef[0].w;
  c[4] = r.coef[1].x; c[5] = r.coef[1].y; c[6] = r.coef[1].z; c[7] = r.coef[1].w;
  for (uint i = 0u; i < (uint)SPMM_NPCA_ARR; ++i) t.coef[i] = (real)c[i];
  return t;
}

SPMM_FN SpmmView wf_rec_view(WfSpmmRec r) {
  SpmmView v;
  v.wo = v3_from_f4(r.wo);
  v.ids[0] = r.vid.x; v.ids[1] = r.vid.y; v.ids[2] = r.vid.z;
  v.w[0] = (real)r.vw.x; v.w[1] = (real)r.vw.y; v.w[2] = (real)r.vw.z;
  return v;
}

/* Texel, cluster, function ids and PCA coefficients of SPMM shading record r (basis part of
 * the light-independent work). The view slots are filled by wf_stage_spmm_view. */
SPMM_FN void wf_stage_spmm_texel(const SPMM_GLOBAL DevSpmmDesc* descs, const SPMM_GLOBAL WfShade* shades,
                                 const SPMM_GLOBAL uint* spmm_shades, SPMM_GLOBAL WfSpmmRec* recs, uint r,
                                 SPMM_TABLES_PARAM) {
  WfShade sh = shades[spmm_shades[r]];
  uint di = m_as_uint(sh.uv.w);
  DevSpmmDesc d = descs[di];
  SpmmTexel t = spmm_texel_uv(SPMM_TABLES, &d, (real)sh.uv.x, (real)sh.uv.y, (real)sh.uv.z);
  WfSpmmRec rec;
  rec.tex = make_uint4(t.texel, t.cluster, t.nfunc, t.fn);
  float c[8];
  for (uint i = 0u; i < 8u; ++i) c[i] = 0.0f;
  for (uint i = 0u; i < (uint)SPMM_NPCA_ARR; ++i) c[i] = (float)t.coef[i];
  rec.coef[0] = make_float4(c[0], c[1], c[2], c[3]);
  rec.coef[1] = make_float4(c[4], c[5], c[6], c[7]);
  rec.wo = sh.wo;
  rec.vid = make_uint4(0u, 0u, 0u, di);
  rec.vw = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  recs[r] = rec;
}

/* View-direction slot weights of SPMM shading record r (residual part). */
SPMM_FN void wf_stage_spmm_view(const SPMM_GLOBAL DevSpmmDesc* descs, DevFrame fr, SPMM_GLOBAL WfSpmmRec* recs,
                                uint r, SPMM_TABLES_PARAM) {
  WfSpmmRec rec = recs[r];
  DevSpmmDesc d = descs[rec.vid.w];
  SpmmView v = spmm_view(SPMM_TABLES, &d, v3_from_f4(rec.wo), (fr.flags & FRAME_RESIDUAL) != 0u);
  rec.vid = make_uint4(v.ids[0], v.ids[1], v.ids[2], rec.vid.w);
  rec.vw = make_float4((float)v.w[0], (float)v.w[1], (float)v.w[2], 0.0f);
  recs[r] = rec;
}

/* The SPMM shading record of SPMM query sq. */
SPMM_FN WfSpmmRec wf_query_rec(const SPMM_GLOBAL WfQuery* queries, const SPMM_GLOBAL uint* spmm_queries,
                               const SPMM_GLOBAL WfShade* shades, const SPMM_GLOBAL WfSpmmRec* recs, uint sq,
                               WfQuery* q) {
  *q = queries[spmm_queries[sq]];
  return recs[m_as_uint(shades[q->id.x].wo.w)];
}

/* Splits SPMM query sq into its (query, term) pairs, one queue per basis model; a pair's slot
 * in `terms` is sq * maxf + k. Terms of models not compiled in are 0 (as brdf_eval). */
SPMM_FN void wf_stage_spmm_expand(const SPMM_GLOBAL DevSpmmDesc* descs, const SPMM_GLOBAL WfQuery* queries,
                                  const SPMM_GLOBAL uint* spmm_queries, const SPMM_GLOBAL WfShade* shades,
                                  const SPMM_GLOBAL WfSpmmRec* recs, uint sq, uint maxf, uint pair_cap,
                                  SPMM_GLOBAL uint* pairs, SPMM_GLOBAL uint* counters, SPMM_GLOBAL float4* terms,
                                  SPMM_TABLES_PARAM) {
  WfQuery q;
  WfSpmmRec rec = wf_query_rec(queries, spmm_queries, shades, recs, sq, &q);
  DevSpmmDesc d = descs[rec.vid.w];
  SpmmTexel t = wf_rec_texel(rec);
  for (uint k = 0u; k < t.nfunc; ++k) {
    float4 kappa;
    V3 n, weight;
    uint model;
    spmm_basis_fetch(SPMM_TABLES, &d, &t, k, &kappa, &n, &model, &weight);
    uint slot = sq * maxf + k;
    if (model < 7u && ((BRDF_MODEL_MASK) & (1u << model)) != 0u) {
      /* queues of the compiled-in models only, in model order */
      uint seg = 0u;
      for (uint b = 0u; b < model; ++b) seg += ((BRDF_MODEL_MASK) >> b) & 1u;
      pairs[seg * pair_cap + queue_push(&counters[WFC_PAIRS + model])] = slot;
    }
    else
      terms[slot] = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  }
}

/* Term of pair p of basis model `model` (a compile-time constant in each wf_basis_<M> kernel,
 * so brdf_eval's switch folds away and the kernel has no divergent branch on the model). */
SPMM_FN void wf_stage_basis(uint model, const SPMM_GLOBAL DevSpmmDesc* descs, const SPMM_GLOBAL WfQuery* queries,
                            const SPMM_GLOBAL uint* spmm_queries, const SPMM_GLOBAL WfShade* shades,
                            const SPMM_GLOBAL WfSpmmRec* recs, const SPMM_GLOBAL uint* pairs, uint p, uint maxf,
                            SPMM_GLOBAL float4* terms, SPMM_TABLES_PARAM) {
  uint slot = pairs[p];
  uint sq = slot / maxf, k = slot - sq * maxf;
  WfQuery q;
  WfSpmmRec rec = wf_query_rec(queries, spmm_queries, shades, recs, sq, &q);
  DevSpmmDesc d = descs[rec.vid.w];
  SpmmTexel t = wf_rec_texel(rec);
  float4 kappa;
  V3 n, weight;
  uint stored_model;
  spmm_basis_fetch(SPMM_TABLES, &d, &t, k, &kappa, &n, &stored_model, &weight);
  real rho = basis_eval(model, kappa, n, v3_from_f4(q.wi), v3_from_f4(rec.wo));
  terms[slot] = f4_from_v3(v3_scale(weight, rho), 0.0f);
}

SPMM_FN int wf_residual_on(DevFrame fr, const DevSpmmDesc* d) {
  return (fr.flags & FRAME_RESIDUAL) != 0u && (d->flags & SPMM_DESC_RESIDUAL) != 0u;
}

#if SPMM_RESIDUAL
/* Residual of SPMM query sq (light slots + PCA sum), parked in the query's f until the sum. */
SPMM_FN void wf_stage_residual(const SPMM_GLOBAL DevSpmmDesc* descs, DevFrame fr, SPMM_GLOBAL WfQuery* queries,
                               const SPMM_GLOBAL uint* spmm_queries, const SPMM_GLOBAL WfShade* shades,
                               const SPMM_GLOBAL WfSpmmRec* recs, uint sq, SPMM_TABLES_PARAM) {
  WfQuery q;
  WfSpmmRec rec = wf_query_rec(queries, spmm_queries, shades, recs, sq, &q);
  DevSpmmDesc d = descs[rec.vid.w];
  if (!wf_residual_on(fr, &d)) return;
  SpmmTexel t = wf_rec_texel(rec);
  SpmmView v = wf_rec_view(rec);
  V3 e = spmm_eval_residual(SPMM_TABLES, &d, &t, &v, v3_from_f4(q.wi), fr.npca);
  queries[spmm_queries[sq]].f = f4_from_v3(e, 0.0f);
}
#endif

/* f of SPMM query sq: the terms summed in order k (spmm_eval_basis's order), then the
 * residual (spmm_eval_light's order). */
SPMM_FN void wf_stage_spmm_sum(const SPMM_GLOBAL DevSpmmDesc* descs, DevFrame fr, SPMM_GLOBAL WfQuery* queries,
                               const SPMM_GLOBAL uint* spmm_queries, const SPMM_GLOBAL WfShade* shades,
                               const SPMM_GLOBAL WfSpmmRec* recs, const SPMM_GLOBAL float4* terms, uint sq,
                               uint maxf) {
  WfQuery q;
  WfSpmmRec rec = wf_query_rec(queries, spmm_queries, shades, recs, sq, &q);
  DevSpmmDesc d = descs[rec.vid.w];
  V3 acc = v3s((real)0);
  for (uint k = 0u; k < rec.tex.z; ++k) acc = v3_add(acc, v3_from_f4(terms[sq * maxf + k]));
#if SPMM_RESIDUAL
  if (wf_residual_on(fr, &d)) acc = v3_add(acc, v3_from_f4(q.f));
#else
  (void)fr;
  (void)d;
#endif
  queries[spmm_queries[sq]].f = f4_from_v3(acc, 0.0f);
}

#endif /* HAS_SPMM */

/* ---------------------------------------------------------------- occlusion, accumulate */

/* Shadow / AO ray of query i, traced only when f != 0 (the megakernel traces no light whose f
 * is 0, and an AO ray with f = 0 adds nothing). Returns 0 (not traced), 1 (shadow ray), 2 (AO). */
SPMM_FN uint wf_stage_occlusion(const SceneBuffers* s, SPMM_GLOBAL WfQuery* queries, uint i,
                                SPMM_GLOBAL uint* status) {
  WfQuery q = queries[i];
  if (q.f.x == 0.0f && q.f.y == 0.0f && q.f.z == 0.0f) return 0u;
  Ray r = ray_make(v3_from_f4(q.o), v3_from_f4(q.d), (real)0, (real)q.o.w);
  int occ = bvh_trace_occluded(s->bvh_nodes, s->bvh_tris, r);
  if (occ & BVH_STACK_OVERFLOW) status_count(status, STATUS_STACK_OVERFLOW);
  queries[i].id.z = q.id.z | WFQ_TRACED | ((occ & 1) ? 0u : WFQ_VISIBLE);
  return (q.id.z & WFQ_AO) != 0u ? 2u : 1u;
}

SPMM_FN void wf_stage_accumulate(DevFrame fr, const SPMM_GLOBAL WfQuery* queries, const SPMM_GLOBAL WfShade* shades,
                                 uint i, SPMM_GLOBAL float4* sum, SPMM_GLOBAL float4* comp,
                                 SPMM_GLOBAL uint* status) {
  WfQuery q = queries[i];
  if ((q.id.z & WFQ_VISIBLE) == 0u) return;
  WfShade sh = shades[q.id.x];
  V3 v = v3_scale(v3_mul(v3_from_f4(sh.tp), v3_from_f4(q.f)), (real)q.d.w);
  accumulate_guarded(sum, comp, status, fr.width * fr.height, q.id.y, m_as_uint(sh.tp.w), v);
}

#endif
