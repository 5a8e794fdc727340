/* SPMM device tables: the per-material descriptor and the table access layer.
 *
 * Layout (host/spmm/pack.cpp builds it; kernels/spmm/README.md documents it): all SPMM
 * materials of a scene share one set of 9 tables, concatenated per material; DevSpmmDesc
 * holds each material's offsets. Tables follow Table 1 of the OptiX SPMM paper (Lopes et al.,
 * "Interactive global illumination rendering of SPMM BTFs", section 4.2), merged where that
 * saves a fetch:
 *   texel    uint    per texel: cluster id (bits 0-15) | number of functions (bits 16-31)
 *   findex   ushort  per texel x max_functions: function index into the material dictionary
 *   weights  float4  per texel x max_functions: alpha_j (rgb; w unused)
 *   dict     float4  2 per dictionary entry: kappa (4 params); normal xyz + model id in w
 *   residual float4  per (cluster, light slot, view slot, term): rgb; term 0 = mean,
 *                    term 1 + i = PCA basis i  (terms of one slot pair are contiguous)
 *   coef     float4  per texel: ceil(npca / 4) float4 of PCA coefficients
 *   geom     float4  4 per triangle (equation 8 record), then 1 per hull edge
 *   grid     uint    per material: n*n+1 cell offsets, then the triangle ids (Lagae & Dutre 2008)
 *   hemi     uint4   per hemicube cell: id0 | id1 << 16, id2 | tri << 16, as_uint(w0), as_uint(w1)
 * Buffers (SpmmTables) or, on the device with SPMM_USE_IMAGES=1, linearized 2D images of
 * width SPMM_IMAGE_WIDTH: element e lives at (e % width, e / width). */
#ifndef SPMMRT_SPMM_DESC_H
#define SPMMRT_SPMM_DESC_H

#include "../common/vec.h"

#ifndef SPMM_NPCA
#define SPMM_NPCA 4 /* compile-time upper bound of PCA terms evaluated (0..8) */
#endif
#ifndef SPMM_RESIDUAL
#define SPMM_RESIDUAL 1
#endif
#ifndef SPMM_USE_IMAGES
#define SPMM_USE_IMAGES 0
#endif
#if SPMM_NPCA > 8
#error "SPMM_NPCA must be at most 8"
#endif
#if SPMM_USE_IMAGES && !defined(SPMM_DEVICE)
#error "SPMM_USE_IMAGES is device-only: the host evaluates the buffer layout"
#endif

#define SPMM_IMAGE_WIDTH_LOG2 12u
#define SPMM_IMAGE_WIDTH (1u << SPMM_IMAGE_WIDTH_LOG2)

#define SPMM_PROJ_EQUIDISTANT 0u  /* r = theta / 90 deg (azimuthal equidistant) */
#define SPMM_PROJ_ORTHOGRAPHIC 1u /* (x, y) of the unit direction (the paper's choice) */

#define SPMM_DESC_RESIDUAL 1u /* residual tables present (mean and npca terms) */
#define SPMM_DESC_HEMICUBE 2u /* slot weights from the hemicube table instead of the grid */
#define SPMM_DESC_HEMI_EXACT 4u /* hemicube: exact weights when inside the cell's triangle */

/* Per-material descriptor. All offsets are in elements of the named table. */
typedef struct DevSpmmDesc {
  uint width, height;   /* texels */
  uint max_functions;   /* functions per texel (depth of findex / weights) */
  uint num_slots;       /* S: light = view slot count */
  uint texel_base;      /* first entry in `texel` */
  uint fn_base;         /* first entry in `findex` and `weights` (texel t: fn_base + t*max_f) */
  uint dict_base;       /* first dictionary entry (2 float4 each in `dict`) */
  uint npca;            /* PCA terms packed (0 when residual is off) */
  uint coef_base;       /* first float4 in `coef` */
  uint coef_stride;     /* float4 per texel in `coef` = ceil(npca / 4) */
  uint residual_base;   /* first float4 in `residual` */
  uint num_clusters;    /* clusters packed (after removing unused ones) */
  uint tri_base;        /* first float4 of the triangle records in `geom` */
  uint num_tris;
  uint hull_base;       /* first float4 of the hull edges in `geom` */
  uint num_hull;
  uint grid_base;       /* first uint in `grid` */
  uint grid_n;          /* grid cells per side */
  uint hemi_base;       /* first uint4 in `hemi` */
  uint hemi_n;          /* hemicube cells per side (0: none) */
  uint projection;      /* SPMM_PROJ_* */
  uint flags;           /* SPMM_DESC_* */
  uint pad0, pad1;
  float grid_lo_x, grid_lo_y; /* lower corner of the grid square (projected plane) */
  float grid_inv_cell;        /* 1 / cell size */
  float hull_cx;              /* centre of the radial hull projection (x); y in hull_cy */
  float hull_cy;
  /* Squared radius about the hull centre inside which every hull edge's gauge term is below 1
   * (so the radial hull projection is the identity): (1 - 1e-5) / max_e |h_e|^2 of the stored
   * edge records, the margin covering the float rounding of the test; 0 = no shortcut. */
  float hull_inner_r2;
  float pad3, pad4;
} DevSpmmDesc;

/* ---- table access: one body, two storage back ends ------------------------------------- */
#if SPMM_USE_IMAGES
/* OpenCL 1.2 forbids image members in structs, so the image back end passes the tables as a
 * parameter list. SPMM_TABLES_PARAM declares them in a function signature, SPMM_TABLES passes
 * them on, SPMM_KERNEL_PARAMS declares them as kernel arguments (same order as buffers). */
#define SPMM_TABLES_PARAM                                                                    \
  __read_only image2d_t spmm_t_texel, __read_only image2d_t spmm_t_findex,                      \
      __read_only image2d_t spmm_t_weights, __read_only image2d_t spmm_t_dict,                  \
      __read_only image2d_t spmm_t_residual, __read_only image2d_t spmm_t_coef,                 \
      __read_only image2d_t spmm_t_geom, __read_only image2d_t spmm_t_grid,                     \
      __read_only image2d_t spmm_t_hemi
#define SPMM_TABLES                                                                          \
  spmm_t_texel, spmm_t_findex, spmm_t_weights, spmm_t_dict, spmm_t_residual, spmm_t_coef, spmm_t_geom,    \
      spmm_t_grid, spmm_t_hemi
#define SPMM_KERNEL_PARAMS SPMM_TABLES_PARAM
#define SPMM_TABLES_INIT /* nothing: kernel arguments are the tables */

__constant sampler_t spmm_sampler = CLK_NORMALIZED_COORDS_FALSE | CLK_ADDRESS_NONE | CLK_FILTER_NEAREST;
SPMM_FN int2 spmm_img_xy(uint e) {
  return (int2)((int)(e & (SPMM_IMAGE_WIDTH - 1u)), (int)(e >> SPMM_IMAGE_WIDTH_LOG2));
}
#define SPMM_FETCH_TEXEL(e) (read_imageui(spmm_t_texel, spmm_sampler, spmm_img_xy(e)).x)
#define SPMM_FETCH_FINDEX(e) (read_imageui(spmm_t_findex, spmm_sampler, spmm_img_xy(e)).x)
#define SPMM_FETCH_WEIGHTS(e) (read_imagef(spmm_t_weights, spmm_sampler, spmm_img_xy(e)))
#define SPMM_FETCH_DICT(e) (read_imagef(spmm_t_dict, spmm_sampler, spmm_img_xy(e)))
#define SPMM_FETCH_RESIDUAL(e) (read_imagef(spmm_t_residual, spmm_sampler, spmm_img_xy(e)))
#define SPMM_FETCH_COEF(e) (read_imagef(spmm_t_coef, spmm_sampler, spmm_img_xy(e)))
#define SPMM_FETCH_GEOM(e) (read_imagef(spmm_t_geom, spmm_sampler, spmm_img_xy(e)))
#define SPMM_FETCH_GRID(e) (read_imageui(spmm_t_grid, spmm_sampler, spmm_img_xy(e)).x)
#define SPMM_FETCH_HEMI(e) (read_imageui(spmm_t_hemi, spmm_sampler, spmm_img_xy(e)))
#else
/* Buffer back end: one struct of table pointers, passed by value. */
typedef struct SpmmTables {
  const SPMM_GLOBAL uint* texel;
  const SPMM_GLOBAL ushort* findex;
  const SPMM_GLOBAL float4* weights;
  const SPMM_GLOBAL float4* dict;
  const SPMM_GLOBAL float4* residual;
  const SPMM_GLOBAL float4* coef;
  const SPMM_GLOBAL float4* geom;
  const SPMM_GLOBAL uint* grid;
  const SPMM_GLOBAL uint4* hemi;
} SpmmTables;
#define SPMM_TABLES_PARAM SpmmTables spmm_tab
#define SPMM_TABLES spmm_tab
#define SPMM_KERNEL_PARAMS                                                                   \
  const SPMM_GLOBAL uint *spmm_t_texel, const SPMM_GLOBAL ushort *spmm_t_findex,                \
      const SPMM_GLOBAL float4 *spmm_t_weights, const SPMM_GLOBAL float4 *spmm_t_dict,          \
      const SPMM_GLOBAL float4 *spmm_t_residual, const SPMM_GLOBAL float4 *spmm_t_coef,         \
      const SPMM_GLOBAL float4 *spmm_t_geom, const SPMM_GLOBAL uint *spmm_t_grid,               \
      const SPMM_GLOBAL uint4 *spmm_t_hemi
/* Use once at the top of a kernel that declared SPMM_KERNEL_PARAMS. */
#define SPMM_TABLES_INIT                                                                     \
  SpmmTables spmm_tab;                                                                       \
  spmm_tab.texel = spmm_t_texel;                                                               \
  spmm_tab.findex = spmm_t_findex;                                                             \
  spmm_tab.weights = spmm_t_weights;                                                           \
  spmm_tab.dict = spmm_t_dict;                                                                 \
  spmm_tab.residual = spmm_t_residual;                                                         \
  spmm_tab.coef = spmm_t_coef;                                                                 \
  spmm_tab.geom = spmm_t_geom;                                                                 \
  spmm_tab.grid = spmm_t_grid;                                                                 \
  spmm_tab.hemi = spmm_t_hemi;
#define SPMM_FETCH_TEXEL(e) (spmm_tab.texel[(e)])
#define SPMM_FETCH_FINDEX(e) ((uint)spmm_tab.findex[(e)])
#define SPMM_FETCH_WEIGHTS(e) (spmm_tab.weights[(e)])
#define SPMM_FETCH_DICT(e) (spmm_tab.dict[(e)])
#define SPMM_FETCH_RESIDUAL(e) (spmm_tab.residual[(e)])
#define SPMM_FETCH_COEF(e) (spmm_tab.coef[(e)])
#define SPMM_FETCH_GEOM(e) (spmm_tab.geom[(e)])
#define SPMM_FETCH_GRID(e) (spmm_tab.grid[(e)])
#define SPMM_FETCH_HEMI(e) (spmm_tab.hemi[(e)])
#endif

#endif
