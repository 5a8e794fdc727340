/* The render pipeline as stage functions: generate -> trace closest -> shade -> trace
 * occlusion -> accumulate. The megakernel (megakernel.cl) composes them per pixel; the host
 * reference device (host/render/reference.cpp) runs the same functions in double; wavefront
 * kernels can call the same stages with queues in between.
 *
 * Illumination model (paper section 4.1):
 * - point/spot/directional lights: one shadow ray each per frame;
 * - area lights (emissive triangles): one shadow ray per light per frame; a point y_k is drawn
 *   uniformly by area over the light's triangles (pdf 1/A), so the per-sample solid-angle
 *   estimate is A cos_l / d^2 and the accumulated sum is that of equation 5,
 *   sum_k f_r cos V (A cos_l / d^2): equation 5's Omega_p(L) estimated per sample (exact under
 *   the pixel jitter, which moves p). The emitted radiance L_e multiplies at resolve time.
 * - ambient occlusion: one cosine-distributed ray of length r per frame (equation 7). The
 *   accumulated value is the unbiased estimate of the ambient-lit reflected radiance,
 *   f cos V / pdf = pi f cos V / cos_s (= albedo * V for a Lambertian surface), scaled by the
 *   ambient radiance at resolve time; the plain AO value of equation 7 is its special case.
 * - perfect mirrors: one ray along the mirror direction, up to max_depth bounces.
 *
 * Every light owns one accumulation plane holding radiance per unit emission; the last plane
 * is the ambient plane. Resolve: L = (sum_k emit_k S_k + ambient S_amb) / N. So changing an
 * emission or the ambient term never resets accumulation (section 4.1).
 *
 * Feature switches (compile-time, derived from the scene by host/render/variant.cpp):
 * HAS_PUNCTUAL, HAS_AREA, HAS_AO, HAS_MIRROR, HAS_TEXTURES, HAS_SPMM. Each defaults to 1 so
 * that host reference builds include everything. */
#ifndef SPMMRT_RENDER_PIPELINE_H
#define SPMMRT_RENDER_PIPELINE_H

#include "../common/rng.h"
#include "../common/sampling.h"
#include "../common/types.h"
#include "../common/vec.h"
#include "../geom/bvh.h"
#include "../geom/intersect.h"
#include "../geom/ray.h"

#ifndef HAS_PUNCTUAL
#define HAS_PUNCTUAL 1
#endif
#ifndef HAS_AREA
#define HAS_AREA 1
#endif
#ifndef HAS_AO
#define HAS_AO 1
#endif
#ifndef HAS_MIRROR
#define HAS_MIRROR 1
#endif
#ifndef HAS_TEXTURES
#define HAS_TEXTURES 1
#endif
#ifndef HAS_SPMM
#define HAS_SPMM 0
#endif
/* SPMM_HOIST=0 recomputes the light-independent material work (stage_material_setup) for
 * every light instead of once per shading point: the paper's original data flow, kept only to
 * measure what the hoisting of section 5.3 buys (perf/hoist_bench). */
#ifndef SPMM_HOIST
#define SPMM_HOIST 1
#endif

#if HAS_SPMM
#include "../spmm/eval.h"
#endif

/* Scene buffers seen by the stages (buffer path; all pointers into device memory). */
typedef struct SceneBuffers {
  const SPMM_GLOBAL BvhNodeT* bvh_nodes; /* layout by -DSPMM_BVH_WIDE8 (device policy) */
  const SPMM_GLOBAL BvhTriT* bvh_tris;
  const SPMM_GLOBAL DevTriangle* tris;
  const SPMM_GLOBAL DevVertex* verts;
  const SPMM_GLOBAL DevMaterial* materials;
  const SPMM_GLOBAL DevTexture* textures;
  const SPMM_GLOBAL uint* texels;       /* RGBA8, sRGB-encoded */
  const SPMM_GLOBAL float* srgb_lut;    /* 256 entries: sRGB byte -> linear */
  const SPMM_GLOBAL DevLight* lights;
  const SPMM_GLOBAL DevEmitterTri* emitters;
#if HAS_SPMM
  const SPMM_GLOBAL DevSpmmDesc* spmm_descs; /* one per bound SPMM material */
#endif
} SceneBuffers;

/* ---------------------------------------------------------------- generate */

SPMM_FN Ray stage_generate(DevCamera cam, uint px, uint py, uint width, uint height, RngKey key) {
  /* progressive jittered antialiasing: one uniformly jittered sample per pixel per frame */
  real sx = ((real)px + rng_uniform(key, DIM_PIXEL_X)) / (real)width;
  real sy = ((real)py + rng_uniform(key, DIM_PIXEL_Y)) / (real)height;
  V3 d = v3_add(v3_from_f4(cam.w), v3_add(v3_scale(v3_from_f4(cam.u), (real)2 * sx - (real)1),
                                          v3_scale(v3_from_f4(cam.v), (real)1 - (real)2 * sy)));
  Ray r;
  r.o = v3_from_f4(cam.eye);
  r.d = v3_norm(d);
  r.tmin = (real)0;
  r.tmax = (real)3.0e38;
  return r;
}

/* ---------------------------------------------------------------- surface */

typedef struct SurfacePoint {
  V3 p;      /* hit position */
  V3 ng;     /* geometric normal, facing the incoming ray */
  V3 ns;     /* shading normal, same hemisphere as ng */
  V3 tangent;/* unit tangent along dP/du, orthogonal to ns */
  V2 uv;
  uint material;
  int front; /* 1 when the ray hit the side the triangle's winding faces */
} SurfacePoint;

SPMM_FN SurfacePoint stage_surface(const SceneBuffers* s, Ray ray, Hit h) {
  SurfacePoint sp;
  DevTriangle tri = s->tris[h.prim];
  DevVertex a = s->verts[tri.v0], b = s->verts[tri.v1], c = s->verts[tri.v2];
  V3 p0 = v3_from_f4(a.pos_u), p1 = v3_from_f4(b.pos_u), p2 = v3_from_f4(c.pos_u);
  real w0 = (real)1 - h.u - h.v;
  V3 e1 = v3_sub(p1, p0), e2 = v3_sub(p2, p0);
  V3 ng = v3_norm(v3_cross(e1, e2));
  sp.front = v3_dot(ng, ray.d) < (real)0;
  if (!sp.front) ng = v3_neg(ng);
  /* barycentric interpolation from the vertices, not o + t d: keeps p on the triangle */
  sp.p = v3_add(v3_add(v3_scale(p0, w0), v3_scale(p1, h.u)), v3_scale(p2, h.v));
  V3 ns = v3_add(v3_add(v3_scale(v3_from_f4(a.normal_v), w0), v3_scale(v3_from_f4(b.normal_v), h.u)),
                 v3_scale(v3_from_f4(c.normal_v), h.v));
  ns = v3_norm(ns);
  if (v3_dot(ns, ng) < (real)0) ns = v3_neg(ns);
  if (!(v3_len2(ns) > (real)0.5)) ns = ng;
  sp.ng = ng;
  sp.ns = ns;
  V2 uv0 = v2((real)a.pos_u.w, (real)a.normal_v.w), uv1 = v2((real)b.pos_u.w, (real)b.normal_v.w),
     uv2 = v2((real)c.pos_u.w, (real)c.normal_v.w);
  sp.uv = v2(uv0.x * w0 + uv1.x * h.u + uv2.x * h.v, uv0.y * w0 + uv1.y * h.u + uv2.y * h.v);
  /* tangent = dP/du (the SPMM material frame's x axis), Gram-Schmidt against ns */
  real du1 = uv1.x - uv0.x, dv1 = uv1.y - uv0.y, du2 = uv2.x - uv0.x, dv2 = uv2.y - uv0.y;
  real det = du1 * dv2 - dv1 * du2;
  V3 t = v3s((real)0);
  if (m_fabs(det) > (real)1e-20) t = v3_scale(v3_sub(v3_scale(e1, dv2), v3_scale(e2, dv1)), (real)1 / det);
  t = v3_sub(t, v3_scale(ns, v3_dot(t, ns)));
  if (v3_len2(t) > (real)1e-24) t = v3_norm(t);
  else t = frame_from_normal(ns).t;
  sp.tangent = t;
  sp.material = tri.material;
  return sp;
}

/* ---------------------------------------------------------------- textures */

SPMM_FN uint tex_wrap(int i, uint n, uint mode) {
  int ni = (int)n;
  if (mode == WRAP_CLAMP) return (uint)m_imin(m_imax(i, 0), ni - 1);
  if (mode == WRAP_MIRROR) {
    int period = 2 * ni;
    int k = i % period;
    if (k < 0) k += period;
    return (uint)(k < ni ? k : period - 1 - k);
  }
  int k = i % ni;
  return (uint)(k < 0 ? k + ni : k);
}

SPMM_FN V3 tex_texel(const SceneBuffers* s, DevTexture t, uint x, uint y) {
  uint p = s->texels[t.offset + y * t.width + x];
  return v3((real)s->srgb_lut[p & 255u], (real)s->srgb_lut[(p >> 8) & 255u],
            (real)s->srgb_lut[(p >> 16) & 255u]);
}

/* Bilinear (or nearest) lookup with the glTF sampler's wrap modes; uv (0,0) = image top-left. */
SPMM_FN V3 tex_sample(const SceneBuffers* s, int index, V2 uv) {
  DevTexture t = s->textures[index];
  uint ws = t.wrap & 255u, wt = (t.wrap >> 8) & 255u;
  real x = uv.x * (real)t.width - (real)0.5, y = uv.y * (real)t.height - (real)0.5;
  /* keep coordinates in a range where float->int is exact before wrapping */
  x = m_fmin(m_fmax(x, (real)-1.0e6), (real)1.0e6);
  y = m_fmin(m_fmax(y, (real)-1.0e6), (real)1.0e6);
  if ((t.wrap >> 16) & 1u) {
    return tex_texel(s, t, tex_wrap((int)m_floor(x + (real)0.5), t.width, ws),
                     tex_wrap((int)m_floor(y + (real)0.5), t.height, wt));
  }
  real fx = m_floor(x), fy = m_floor(y);
  real ax = x - fx, ay = y - fy;
  int ix = (int)fx, iy = (int)fy;
  uint x0 = tex_wrap(ix, t.width, ws), x1 = tex_wrap(ix + 1, t.width, ws);
  uint y0 = tex_wrap(iy, t.height, wt), y1 = tex_wrap(iy + 1, t.height, wt);
  V3 c00 = tex_texel(s, t, x0, y0), c10 = tex_texel(s, t, x1, y0);
  V3 c01 = tex_texel(s, t, x0, y1), c11 = tex_texel(s, t, x1, y1);
  return v3_lerp(v3_lerp(c00, c10, ax), v3_lerp(c01, c11, ax), ay);
}

/* ---------------------------------------------------------------- materials */

/* Everything about the material at a shading point that does not depend on the light
 * direction, computed once per shading point and reused by every light (the paper's own
 * proposal, section 5.3). */
typedef struct ShadeCtx {
  V3 albedo;      /* Lambertian albedo of plain materials */
  Frame frame;    /* tangent frame: t = dP/du, n = shading normal */
  V3 wo_local;
  int is_spmm;
#if HAS_SPMM
  DevSpmmDesc spmm_desc; /* private copy of the material's table descriptor */
  SpmmTexel spmm_texel;  /* texel, cluster, function ids, PCA coefficients */
  SpmmView spmm_view;    /* view-direction slot weights */
  uint npca;
  int residual;
#endif
} ShadeCtx;

/* The light-independent part every material has: albedo, shading frame, wo in that frame.
 * is_spmm is set from the material's flags; the SPMM part is stage_material_spmm. */
SPMM_FN ShadeCtx stage_material_frame(const SceneBuffers* s, DevMaterial m, SurfacePoint sp, V3 wo) {
  ShadeCtx c;
  c.albedo = v3_from_f4(m.base_color);
#if HAS_TEXTURES
  if ((m.flags & MAT_TEXTURED) != 0u) {
    V2 uvt = v2(sp.uv.x * (real)m.uv_xform0.x + sp.uv.y * (real)m.uv_xform0.y + (real)m.uv_xform0.z,
                sp.uv.x * (real)m.uv_xform1.x + sp.uv.y * (real)m.uv_xform1.y + (real)m.uv_xform1.z);
    c.albedo = v3_mul(c.albedo, tex_sample(s, m.base_tex, uvt));
  }
#else
  (void)s;
#endif
  c.frame.n = sp.ns;
  c.frame.t = sp.tangent;
  c.frame.b = v3_cross(sp.ns, sp.tangent);
  c.wo_local = frame_to_local(c.frame, wo);
  c.is_spmm = 0;
#if HAS_SPMM
  c.is_spmm = (m.flags & MAT_SPMM) != 0u;
#endif
  return c;
}

#if HAS_SPMM
/* The light-independent SPMM work of one shading point: texel, cluster and function ids, PCA
 * coefficients (SpmmTexel) and the view-direction slot weights (SpmmView). */
SPMM_FN void stage_material_spmm(const SceneBuffers* s, DevMaterial m, SurfacePoint sp, DevFrame fr,
                                 ShadeCtx* c, SPMM_TABLES_PARAM) {
  c->npca = fr.npca;
  c->residual = (fr.flags & FRAME_RESIDUAL) != 0u;
  c->spmm_desc = s->spmm_descs[m.spmm];
  c->spmm_texel = spmm_texel_uv(SPMM_TABLES, &c->spmm_desc, sp.uv.x, sp.uv.y, (real)m.spmm_uv_scale);
  c->spmm_view = spmm_view(SPMM_TABLES, &c->spmm_desc, c->wo_local, c->residual);
}
#endif

SPMM_FN ShadeCtx stage_material_setup(const SceneBuffers* s, DevMaterial m, SurfacePoint sp, V3 wo,
                                      DevFrame fr
#if HAS_SPMM
                                      , SPMM_TABLES_PARAM
#endif
) {
  ShadeCtx c = stage_material_frame(s, m, sp, wo);
#if HAS_SPMM
  if (c.is_spmm) stage_material_spmm(s, m, sp, fr, &c, SPMM_TABLES);
#else
  (void)fr;
#endif
  return c;
}

/* Lambertian f_r cos for a light direction wl in the shading frame (both above the horizon). */
SPMM_FN V3 stage_plain_eval(const ShadeCtx* c, V3 wl) { return v3_scale(c->albedo, wl.z * SPMM_INV_PI); }

/* f_r * cos(theta_i) for light direction wi (world, unit). For SPMM materials the BTF of
 * equation 1 already carries the cosine of each basis (equation 2). */
SPMM_FN V3 stage_material_eval(const ShadeCtx* c, V3 wi
#if HAS_SPMM
                               , SPMM_TABLES_PARAM
#endif
) {
  V3 wl = frame_to_local(c->frame, wi);
  if (wl.z <= (real)0 || c->wo_local.z <= (real)0) return v3s((real)0);
#if HAS_SPMM
  if (c->is_spmm)
    return spmm_eval_light(SPMM_TABLES, &c->spmm_desc, &c->spmm_texel, &c->spmm_view, wl, c->npca, c->residual);
#endif
  return stage_plain_eval(c, wl);
}

/* ---------------------------------------------------------------- lights */

/* A shadow query: the ray to test and the contribution (per unit emission) if unoccluded. */
typedef struct LightSample {
  Ray shadow;
  V3 wi;
  real weight; /* geometric factor: 1/d^2 (point), 1 (directional), A cos_l / d^2 (area) */
  int valid;
} LightSample;

SPMM_FN LightSample stage_sample_light(const SceneBuffers* s, uint k, SurfacePoint sp, RngKey key,
                                       uint dim_base, real scene_scale) {
  LightSample ls;
  ls.valid = 0;
  ls.weight = (real)0;
  ls.wi = v3s((real)0);
  DevLight L = s->lights[k];
  V3 target;
  real dist = (real)3.0e38;
  if (L.kind == LIGHT_DIRECTIONAL) {
#if HAS_PUNCTUAL
    ls.wi = v3_neg(v3_from_f4(L.dir));
    ls.weight = (real)1;
    target = v3_madd(sp.p, ls.wi, (real)4 * scene_scale);
#else
    return ls;
#endif
  } else if (L.kind == LIGHT_AREA) {
#if HAS_AREA
    /* pick a triangle with probability area_i / A (inverse CDF), then a uniform point on it:
       overall pdf 1/A with respect to area */
    real u0 = rng_uniform(key, dim_base + 0u) * (real)L.area;
    uint lo = L.first, hi = L.first + L.count - 1u;
    while (lo < hi) {
      uint mid = (lo + hi) >> 1;
      if ((real)s->emitters[mid].e1.w < u0) lo = mid + 1u;
      else hi = mid;
    }
    DevEmitterTri et = s->emitters[lo];
    V2 b = sample_triangle_uniform(rng_uniform(key, dim_base + 1u), rng_uniform(key, dim_base + 2u));
    V3 e1 = v3_from_f4(et.e1), e2 = v3_from_f4(et.e2);
    V3 y = v3_add(v3_from_f4(et.p0), v3_add(v3_scale(e1, b.x), v3_scale(e2, b.y)));
    V3 nl = v3_norm(v3_cross(e1, e2));
    V3 d = v3_sub(y, sp.p);
    real d2 = v3_len2(d);
    if (!(d2 > (real)0)) return ls;
    dist = m_sqrt(d2);
    ls.wi = v3_scale(d, (real)1 / dist);
    real cos_l = -v3_dot(nl, ls.wi); /* emitters emit from the front face only */
    if (cos_l <= (real)0) return ls;
    ls.weight = (real)L.area * cos_l / d2;
    /* the shadow ray stops short of the light itself, from the light side as well */
    target = v3_add(y, v3_scale(nl, (real)1e-4 * scene_scale));
#else
    return ls;
#endif
  } else {
#if HAS_PUNCTUAL
    V3 d = v3_sub(v3_from_f4(L.pos), sp.p);
    real d2 = v3_len2(d);
    if (!(d2 > (real)0)) return ls;
    dist = m_sqrt(d2);
    ls.wi = v3_scale(d, (real)1 / dist);
    ls.weight = (real)1 / d2;
    if (L.kind == LIGHT_SPOT) {
      /* glTF KHR_lights_punctual recommended smooth falloff between the cones */
      real cd = -v3_dot(ls.wi, v3_from_f4(L.dir));
      real t = (cd - (real)L.dir.w) / m_fmax((real)L.cos_inner - (real)L.dir.w, (real)1e-6);
      t = m_fmin(m_fmax(t, (real)0), (real)1);
      ls.weight *= t * t;
    }
    target = v3_from_f4(L.pos);
#else
    return ls;
#endif
  }
  if (v3_dot(ls.wi, sp.ng) <= (real)0 || !(ls.weight > (real)0)) return ls;
  ls.shadow.o = offset_ray_origin(sp.p, sp.ng);
  V3 sd = v3_sub(target, ls.shadow.o);
  real sl = v3_len(sd);
  ls.shadow.d = v3_scale(sd, (real)1 / sl);
  ls.shadow.tmin = (real)0;
  ls.shadow.tmax = sl * (real)0.9999;
  ls.valid = 1;
  return ls;
}

/* ---------------------------------------------------------------- accumulate */

/* Compensated (Kahan) accumulation: the running sum keeps ~float precision over 1e6 frames,
 * where a plain float sum would drift by the accumulated rounding of each add. */
SPMM_FN void stage_accumulate(SPMM_GLOBAL float4* sum, SPMM_GLOBAL float4* comp, uint idx, V3 v) {
  float4 s = sum[idx], c = comp[idx];
  float yx = (float)v.x - c.x, yy = (float)v.y - c.y, yz = (float)v.z - c.z;
  float tx = s.x + yx, ty = s.y + yy, tz = s.z + yz;
  c.x = (tx - s.x) - yx; c.y = (ty - s.y) - yy; c.z = (tz - s.z) - yz;
  s.x = tx; s.y = ty; s.z = tz;
  sum[idx] = s;
  comp[idx] = c;
}

/* Adds v to plane `plane` of pixel `pixel` unless it is non-finite; those are counted. */
SPMM_FN void accumulate_guarded(SPMM_GLOBAL float4* sum, SPMM_GLOBAL float4* comp,
                                SPMM_GLOBAL uint* status, uint num_pixels, uint plane,
                                uint pixel, V3 v) {
  /* Samples beyond 1e30 are dropped too: two of them would overflow the float sum to +Inf and
   * the Kahan correction to NaN for the rest of the run (docs/NUMERICS.md). */
  if (!v3_is_finite(v) || m_fmax(m_fabs(v.x), m_fmax(m_fabs(v.y), m_fabs(v.z))) > (real)1e30) {
    status_count(status, STATUS_NONFINITE);
    status_set_first(status, STATUS_FIRST_BAD, pixel + 1u);
    return;
  }
  if (v.x == (real)0 && v.y == (real)0 && v.z == (real)0) return;
  stage_accumulate(sum, comp, plane * num_pixels + pixel, v);
}

SPMM_FN V3 reflect_dir(V3 d, V3 n) { return v3_sub(d, v3_scale(n, (real)2 * v3_dot(d, n))); }

/* The perfect mirror's continuation ray. */
SPMM_FN Ray stage_mirror_ray(Ray ray, SurfacePoint sp) {
  Ray r;
  r.d = v3_norm(reflect_dir(ray.d, sp.ng));
  r.o = offset_ray_origin(sp.p, sp.ng);
  r.tmin = (real)0;
  r.tmax = (real)3.0e38;
  return r;
}

/* The frame's AO ray (equation 7): cosine-distributed about ns, length ao_radius. Returns 0
 * when the direction falls below the geometric surface; *weight = 1 / pdf * cos = pi / cos_s
 * (the estimator f cos / pdf multiplies f cos by it). */
SPMM_FN int stage_sample_ao(SurfacePoint sp, RngKey key, DevFrame fr, Ray* ar, real* weight) {
  V3 l = sample_cosine_hemisphere(rng_uniform(key, DIM_AO_U), rng_uniform(key, DIM_AO_V));
  Frame nf = frame_from_normal(sp.ns);
  V3 wi = frame_to_world(nf, l);
  if (!(v3_dot(wi, sp.ng) > (real)0 && l.z > (real)0)) return 0;
  ar->o = offset_ray_origin(sp.p, sp.ng);
  ar->d = wi;
  ar->tmin = (real)0;
  ar->tmax = (real)fr.ao_radius;
  *weight = SPMM_PI / l.z;
  return 1;
}

/* ---------------------------------------------------------------- one pixel, one frame */

/* Traces one sample for pixel `pixel` and adds its contributions to the planes. Returns the
 * packed ray counts (RAYCOUNT_*). */
SPMM_FN uint render_pixel(const SceneBuffers* s, DevCamera cam, DevFrame fr, uint pixel,
                          SPMM_GLOBAL float4* sum, SPMM_GLOBAL float4* comp, SPMM_GLOBAL uint* status
#if HAS_SPMM
                          , SPMM_TABLES_PARAM
#endif
) {
  uint num_pixels = fr.width * fr.height;
  uint px = pixel % fr.width, py = pixel / fr.width;
  RngKey key;
  key.pixel = pixel;
  key.frame = fr.frame;
  key.seed = fr.seed;
  Ray ray = stage_generate(cam, px, py, fr.width, fr.height, key);
  V3 throughput = v3s((real)1);
  uint n_shadow = 0u, n_ao = 0u, n_spec = 0u;
  uint ambient_plane = fr.num_planes - 1u;
  for (uint depth = 0u; depth <= fr.max_depth; ++depth) {
    Hit hit;
    int traced = bvh_trace_closest(s->bvh_nodes, s->bvh_tris, ray, &hit);
    if (traced & BVH_STACK_OVERFLOW) status_count(status, STATUS_STACK_OVERFLOW);
    if (!(traced & 1)) break;
    SurfacePoint sp = stage_surface(s, ray, hit);
    DevMaterial m = s->materials[sp.material];
    V3 wo = v3_neg(ray.d);
    if ((m.flags & MAT_EMISSIVE) != 0u && m.light >= 0 && sp.front) {
      /* the emitter seen directly (or in a mirror): radiance = L_e, i.e. 1 per unit emission */
      accumulate_guarded(sum, comp, status, num_pixels, (uint)m.light, pixel, throughput);
    }
#if HAS_MIRROR
    if ((m.flags & MAT_MIRROR) != 0u) {
      if (depth == fr.max_depth) break;
      throughput = v3_mul(throughput, v3_from_f4(m.base_color));
      ray = stage_mirror_ray(ray, sp);
      ++n_spec;
      continue;
    }
#endif
    if ((m.flags & MAT_EMISSIVE) != 0u) break; /* emitters do not reflect */
    ShadeCtx ctx = stage_material_setup(s, m, sp, wo, fr
#if HAS_SPMM
                                        , SPMM_TABLES
#endif
    );
    for (uint k = 0u; k < fr.num_lights; ++k) {
      LightSample ls = stage_sample_light(s, k, sp, key, DIM_LIGHT_BASE + 4u * (depth * fr.num_lights + k),
                                          (real)fr.scene_scale);
      if (!ls.valid) continue;
#if !SPMM_HOIST
      ctx = stage_material_setup(s, m, sp, wo, fr
#if HAS_SPMM
                                 , SPMM_TABLES
#endif
      );
#endif
      V3 f = stage_material_eval(&ctx, ls.wi
#if HAS_SPMM
                                 , SPMM_TABLES
#endif
      );
      if (f.x == (real)0 && f.y == (real)0 && f.z == (real)0) continue;
      ++n_shadow;
      int occ = bvh_trace_occluded(s->bvh_nodes, s->bvh_tris, ls.shadow);
      if (occ & BVH_STACK_OVERFLOW) status_count(status, STATUS_STACK_OVERFLOW);
      if (occ & 1) continue;
      accumulate_guarded(sum, comp, status, num_pixels, k, pixel, v3_scale(v3_mul(throughput, f), ls.weight));
    }
#if HAS_AO
    if ((fr.flags & FRAME_AO) != 0u) {
      Ray ar;
      real aw;
      if (stage_sample_ao(sp, key, fr, &ar, &aw)) {
        ++n_ao;
        int occ = bvh_trace_occluded(s->bvh_nodes, s->bvh_tris, ar);
        if (occ & BVH_STACK_OVERFLOW) status_count(status, STATUS_STACK_OVERFLOW);
        if (!(occ & 1)) {
          V3 f = stage_material_eval(&ctx, ar.d
#if HAS_SPMM
                                     , SPMM_TABLES
#endif
          );
          accumulate_guarded(sum, comp, status, num_pixels, ambient_plane, pixel,
                             v3_scale(v3_mul(throughput, f), aw));
        }
      }
    }
#endif
    break;
  }
  return RAYCOUNT_SHADOW(m_imin(n_shadow, 65535u)) | RAYCOUNT_AO(m_imin(n_ao, 255u)) |
         RAYCOUNT_SPEC(m_imin(n_spec, 255u));
}

/* Resolve: linear radiance of pixel `pixel` after `frames` frames, from the planes. */
/* The compensated sum of plane k is sum - comp (Kahan's running correction). */
SPMM_FN V3 plane_value(const SPMM_GLOBAL float4* sum, const SPMM_GLOBAL float4* comp, uint idx) {
  return v3_sub(v3_from_f4(sum[idx]), v3_from_f4(comp[idx]));
}

SPMM_FN float4 resolve_pixel(const SPMM_GLOBAL float4* sum, const SPMM_GLOBAL float4* comp,
                             const SPMM_GLOBAL DevLight* lights, uint num_lights, uint num_pixels,
                             uint pixel, uint frames, float4 ambient) {
  V3 acc = v3s((real)0);
  for (uint k = 0u; k < num_lights; ++k)
    acc = v3_add(acc, v3_mul(v3_from_f4(lights[k].emit), plane_value(sum, comp, k * num_pixels + pixel)));
  acc = v3_add(acc, v3_mul(v3_from_f4(ambient), plane_value(sum, comp, num_lights * num_pixels + pixel)));
  real inv = frames > 0u ? (real)1 / (real)frames : (real)0;
  return f4_from_v3(v3_scale(acc, inv), 1.0f);
}

#endif
