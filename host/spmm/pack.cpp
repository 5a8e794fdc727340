// SPMM device packing (see pack.h and kernels/spmm/README.md).
#define SPMM_REAL double
#include "spmm/pack.h"

#include <CL/cl.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>

#include "scene/scene.h"

namespace spmmrt::spmm {

static_assert(sizeof(DevSpmmDesc) == 128, "DevSpmmDesc: 32 4-byte words");
static_assert(sizeof(DevSpmmDesc) % 16 == 0, "DevSpmmDesc: arrays of it must keep 16-byte alignment");
static_assert(offsetof(DevSpmmDesc, grid_lo_x) == 96, "DevSpmmDesc layout");
static_assert(sizeof(float4) == 16 && sizeof(uint4) == 16, "vector layout");

namespace {

std::string where(const Material& m, size_t i) {
  return "SPMM material '" + (m.name.empty() ? std::to_string(i) : m.name) + "'";
}
[[noreturn]] void bad(const Material& m, size_t i, const std::string& field, const std::string& msg) {
  throw InputError(where(m, i) + ", field " + field + ": " + msg);
}

void validate(const Material& m, size_t mi, const PackOptions& o) {
  const size_t T = m.texels();
  if (m.width == 0 || m.height == 0) bad(m, mi, "width/height", "must be positive");
  if (m.clusters.empty()) bad(m, mi, "clusters", "no clusters");
  if (m.cluster_id.size() != T) bad(m, mi, "cluster_id", "size != width * height");
  if (m.num_functions.size() != T) bad(m, mi, "num_functions", "size != width * height");
  if (m.function_index.size() != T * m.max_functions) bad(m, mi, "function_index", "size != texels * max_functions");
  if (m.weights.size() != T * m.max_functions * (m.rgb_weights ? 3 : 1)) bad(m, mi, "weights", "size mismatch");
  for (size_t t = 0; t < T; ++t) {
    if (m.cluster_id[t] >= m.clusters.size()) bad(m, mi, "cluster_id", "texel " + std::to_string(t) + " out of range");
    if (m.num_functions[t] > m.max_functions) bad(m, mi, "num_functions", "texel " + std::to_string(t) + " > max_functions");
    const auto& dict = m.clusters[m.cluster_id[t]].dictionary;
    for (uint32_t k = 0; k < m.num_functions[t]; ++k)
      if (m.function_index[t * m.max_functions + k] >= dict.size())
        bad(m, mi, "function_index", "texel " + std::to_string(t) + " indexes past its cluster dictionary");
  }
  for (size_t c = 0; c < m.clusters.size(); ++c)
    for (const auto& f : m.clusters[c].dictionary)
      if (uint32_t(f.model) >= uint32_t(kNumModels)) bad(m, mi, "clusters[" + std::to_string(c) + "].dictionary", "bad model id");
  if (o.residual) {
    const size_t S = m.slot_count();
    if (S < 3 || S > 65535) bad(m, mi, "slots", "need 3..65535 slots for the residual");
    if (m.pca_coef.size() != T * m.npca) bad(m, mi, "pca_coef", "size != texels * npca");
    for (size_t c = 0; c < m.clusters.size(); ++c) {
      const auto& cl = m.clusters[c];
      if (cl.residual_mean.size() != 3 * S * S) bad(m, mi, "clusters[" + std::to_string(c) + "].residual_mean", "size != 3 S^2");
      if (cl.residual_basis.size() < m.npca) bad(m, mi, "clusters[" + std::to_string(c) + "].residual_basis", "fewer than npca vectors");
      for (uint32_t i = 0; i < m.npca; ++i)
        if (cl.residual_basis[i].size() != 3 * S * S) bad(m, mi, "clusters[" + std::to_string(c) + "].residual_basis", "size != 3 S^2");
    }
  }
}

struct TableSpec { const char* name; const char* format; const char* image_format; uint32_t bytes; uint32_t order, type; };
const TableSpec kSpecs[kNumTables] = {
    {"texel", "uint (cluster | nfunc << 16)", "CL_R/CL_UNSIGNED_INT32", 4, CL_R, CL_UNSIGNED_INT32},
    {"findex", "ushort", "CL_R/CL_UNSIGNED_INT16", 2, CL_R, CL_UNSIGNED_INT16},
    {"weights", "float4 (rgb)", "CL_RGBA/CL_FLOAT", 16, CL_RGBA, CL_FLOAT},
    {"dict", "float4 x2 (kappa; normal, model)", "CL_RGBA/CL_FLOAT", 16, CL_RGBA, CL_FLOAT},
    {"residual", "float4 (rgb) per pair x (1 + npca)", "CL_RGBA/CL_FLOAT", 16, CL_RGBA, CL_FLOAT},
    {"coef", "float4", "CL_RGBA/CL_FLOAT", 16, CL_RGBA, CL_FLOAT},
    {"geom", "float4 (4 per triangle, 1 per hull edge)", "CL_RGBA/CL_FLOAT", 16, CL_RGBA, CL_FLOAT},
    {"grid", "uint (offsets, triangle ids)", "CL_R/CL_UNSIGNED_INT32", 4, CL_R, CL_UNSIGNED_INT32},
    {"hemi", "uint4 (ids, weight bits)", "CL_RGBA/CL_UNSIGNED_INT32", 16, CL_RGBA, CL_UNSIGNED_INT32},
};

template <class T>
void append(std::vector<uint8_t>& blob, const T& v) {
  size_t o = blob.size();
  blob.resize(o + sizeof(T));
  std::memcpy(blob.data() + o, &v, sizeof(T));
}

}  // namespace

SpmmTables host_tables(const PackedSpmm& p) {
  SpmmTables t{};
  t.texel = table_data<uint32_t>(p.tables[kTexel]);
  t.findex = table_data<uint16_t>(p.tables[kFindex]);
  t.weights = table_data<float4>(p.tables[kWeights]);
  t.dict = table_data<float4>(p.tables[kDict]);
  t.residual = table_data<float4>(p.tables[kResidual]);
  t.coef = table_data<float4>(p.tables[kCoef]);
  t.geom = table_data<float4>(p.tables[kGeom]);
  t.grid = table_data<uint32_t>(p.tables[kGrid]);
  t.hemi = table_data<uint4>(p.tables[kHemi]);
  return t;
}

std::string pack_report(const PackedSpmm& p) {
  std::string r;
  char line[256];
  std::snprintf(line, sizeof line, "%-9s %-42s %12s %12s\n", "table", "format", "elements", "bytes");
  r += line;
  std::snprintf(line, sizeof line, "%-9s %-42s %12zu %12zu\n", "desc", "DevSpmmDesc", p.descs.size(),
                p.descs.size() * sizeof(DevSpmmDesc));
  r += line;
  for (const auto& t : p.tables) {
    std::snprintf(line, sizeof line, "%-9s %-42s %12llu %12llu\n", t.name.c_str(), t.format.c_str(),
                  (unsigned long long)t.elements, (unsigned long long)t.bytes);
    r += line;
  }
  std::snprintf(line, sizeof line, "%-9s %-42s %12s %12llu\n", "total", "", "", (unsigned long long)p.total_bytes());
  r += line;
  return r;
}

uint64_t PackedSpmm::total_bytes() const {
  uint64_t b = descs.size() * sizeof(DevSpmmDesc);
  for (const auto& t : tables) b += t.bytes;
  return b;
}

PackedSpmm pack_materials(const std::vector<const Material*>& mats, const PackOptions& opts) {
  if (opts.npca > 8) throw InputError("SPMM packing: npca must be at most 8 (SPMM_NPCA bound)");
  PackedSpmm P;
  P.options = opts;
  P.tables.resize(kNumTables);
  auto& B = P.tables;
  uint64_t n_texel = 0, n_fn = 0, n_dict = 0, n_res = 0, n_coef = 0, n_geom = 0, n_grid = 0, n_hemi = 0;
  struct SharedSlots { SlotTables tables; uint64_t geom_base = 0, grid_base = 0, hemi_base = 0; };
  std::map<std::vector<std::array<float, 3>>, SharedSlots> slot_cache;
  for (size_t mi = 0; mi < mats.size(); ++mi) {
    if (!mats[mi]) throw InputError("SPMM packing: material " + std::to_string(mi) + " is null");
    const Material& m = *mats[mi];
    validate(m, mi, opts);
    const size_t T = m.texels(), S = m.slot_count();
    DevSpmmDesc d{};
    d.width = m.width;
    d.height = m.height;
    d.max_functions = m.max_functions;
    // Clusters that occur in the texel data, in increasing original order.
    std::vector<int64_t> remap(m.clusters.size(), -1);
    for (size_t t = 0; t < T; ++t) remap[m.cluster_id[t]] = 0;
    std::vector<uint32_t> used;
    for (size_t c = 0; c < m.clusters.size(); ++c)
      if (remap[c] >= 0) { remap[c] = int64_t(used.size()); used.push_back(uint32_t(c)); }
    if (used.size() > 65535) bad(m, mi, "clusters", "more than 65535 clusters in use");
    P.cluster_map.push_back(used);
    d.num_clusters = uint32_t(used.size());
    // Dictionary of the used clusters (material-relative entry ids).
    std::vector<uint32_t> dict_off(m.clusters.size(), 0);
    d.dict_base = uint32_t(n_dict);
    uint32_t nd = 0;
    for (uint32_t oc : used) {
      dict_off[oc] = nd;
      for (const auto& f : m.clusters[oc].dictionary) {
        append(B[kDict].blob, make_float4(f.params[0], f.params[1], f.params[2], f.params[3]));
        append(B[kDict].blob, make_float4(f.normal[0], f.normal[1], f.normal[2], float(uint32_t(f.model))));
        ++nd;
      }
    }
    if (nd > 65536) bad(m, mi, "clusters", "more than 65536 dictionary entries (function indexes are 16-bit)");
    n_dict += nd;
    // Per texel tables.
    d.texel_base = uint32_t(n_texel);
    d.fn_base = uint32_t(n_fn);
    const uint32_t wc = m.rgb_weights ? 3 : 1;
    for (size_t t = 0; t < T; ++t) {
      uint32_t nc = uint32_t(remap[m.cluster_id[t]]);
      append(B[kTexel].blob, uint32_t(nc | (uint32_t(m.num_functions[t]) << 16)));
      for (uint32_t k = 0; k < m.max_functions; ++k) {
        size_t f = t * m.max_functions + k;
        bool live = k < m.num_functions[t];
        append(B[kFindex].blob, uint16_t(live ? dict_off[m.cluster_id[t]] + m.function_index[f] : 0));
        const float* w = &m.weights[f * wc];
        append(B[kWeights].blob, live ? make_float4(w[0], w[wc > 1 ? 1 : 0], w[wc > 1 ? 2 : 0], 0.f)
                                      : make_float4(0.f, 0.f, 0.f, 0.f));
      }
    }
    n_texel += T;
    n_fn += T * m.max_functions;
    if (n_texel > 0xffffffffull || n_fn > 0xffffffffull) bad(m, mi, "width/height", "tables exceed 2^32 entries");
    // Residual.
    if (opts.residual) {
      d.flags |= SPMM_DESC_RESIDUAL;
      d.npca = std::min(opts.npca, m.npca);
      d.num_slots = uint32_t(S);
      d.coef_base = uint32_t(n_coef);
      d.coef_stride = (d.npca + 3) / 4;
      for (size_t t = 0; t < T && d.coef_stride > 0; ++t)
        for (uint32_t q = 0; q < d.coef_stride; ++q) {
          float c[4] = {0, 0, 0, 0};
          for (uint32_t k = 0; k < 4; ++k)
            if (4 * q + k < d.npca) c[k] = m.pca_coef[t * m.npca + 4 * q + k];
          append(B[kCoef].blob, make_float4(c[0], c[1], c[2], c[3]));
        }
      n_coef += T * d.coef_stride;
      d.residual_base = uint32_t(n_res);
      for (uint32_t oc : used) {
        const Cluster& cl = m.clusters[oc];
        for (size_t l = 0; l < S; ++l)
          for (size_t v = 0; v < S; ++v) {
            auto at = [&](const std::vector<float>& tab, size_t ch) { return tab[(ch * S + l) * S + v]; };
            append(B[kResidual].blob, make_float4(at(cl.residual_mean, 0), at(cl.residual_mean, 1), at(cl.residual_mean, 2), 0.f));
            for (uint32_t i = 0; i < d.npca; ++i) {
              const auto& b = cl.residual_basis[i];
              append(B[kResidual].blob, make_float4(at(b, 0), at(b, 1), at(b, 2), 0.f));
            }
          }
      }
      n_res += uint64_t(used.size()) * S * S * (1 + d.npca);
      if (n_res > 0xffffffffull) bad(m, mi, "clusters", "residual table exceeds 2^32 entries");
      // Slot interpolation tables, appended once per distinct slot set and shared.
      auto it = slot_cache.find(m.slots);
      if (it == slot_cache.end()) {
        std::string what = where(m, mi) + ", field slots";
        Triangulation tri = triangulate_slots(m.slots, opts.projection, what.c_str());
        SharedSlots sh;
        sh.tables = build_slot_tables(tri, opts.grid_n, opts.hemicube ? opts.hemicube_n : 0);
        sh.geom_base = n_geom;
        sh.grid_base = n_grid;
        sh.hemi_base = n_hemi;
        for (const float4& g : sh.tables.geom) append(B[kGeom].blob, g);
        for (uint32_t g : sh.tables.grid) append(B[kGrid].blob, g);
        for (const uint4& h : sh.tables.hemi) append(B[kHemi].blob, h);
        n_geom += sh.tables.geom.size();
        n_grid += sh.tables.grid.size();
        n_hemi += sh.tables.hemi.size();
        it = slot_cache.emplace(m.slots, std::move(sh)).first;
      }
      const SharedSlots& sh = it->second;
      const DevSpmmDesc& sd = sh.tables.desc;
      d.projection = sd.projection;
      d.tri_base = uint32_t(sh.geom_base) + sd.tri_base;
      d.num_tris = sd.num_tris;
      d.hull_base = uint32_t(sh.geom_base) + sd.hull_base;
      d.num_hull = sd.num_hull;
      d.hull_cx = sd.hull_cx;
      d.hull_cy = sd.hull_cy;
      d.hull_inner_r2 = sd.hull_inner_r2;
      d.grid_base = uint32_t(sh.grid_base);
      d.grid_n = sd.grid_n;
      d.grid_lo_x = sd.grid_lo_x;
      d.grid_lo_y = sd.grid_lo_y;
      d.grid_inv_cell = sd.grid_inv_cell;
      if (opts.hemicube) {
        d.flags |= SPMM_DESC_HEMICUBE | (opts.hemicube_exact ? SPMM_DESC_HEMI_EXACT : 0u);
        d.hemi_base = uint32_t(sh.hemi_base);
        d.hemi_n = sd.hemi_n;
      }
    }
    P.descs.push_back(d);
  }
  const uint64_t counts[kNumTables] = {n_texel, n_fn, n_fn, 2 * n_dict, n_res, n_coef, n_geom, n_grid, n_hemi};
  for (uint32_t i = 0; i < kNumTables; ++i) {
    PackedTable& t = B[i];
    const TableSpec& s = kSpecs[i];
    t.name = s.name;
    t.element_bytes = s.bytes;
    t.elements = counts[i];
    // Never hand out an empty table: kernel arguments (and images) need an object; omitted
    // tables get one zero element (elements stays 0).
    uint64_t slots = std::max<uint64_t>(t.elements, 1);
    if (opts.images) {
      t.format = s.image_format;
      t.cl_channel_order = s.order;
      t.cl_channel_type = s.type;
      t.image_width = SPMM_IMAGE_WIDTH;
      t.image_height = uint32_t((slots + SPMM_IMAGE_WIDTH - 1) / SPMM_IMAGE_WIDTH);
      slots = uint64_t(t.image_width) * t.image_height;
    } else {
      t.format = s.format;
    }
    t.blob.resize(slots * s.bytes, 0);
    t.bytes = t.blob.size();
  }
  return P;
}

}  // namespace spmmrt::spmm
