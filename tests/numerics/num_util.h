// Shared helpers of the numerics suite (tests/numerics): the OpenCL device (PoCL here), the
// probe program, quantiles, the relative error used throughout, and the table rows the tests
// print (docs/NUMERICS.md is assembled from them).
#pragma once

#include <CL/opencl.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace numtest {

struct Cl {
  cl::Context ctx;
  cl::Device dev;
  cl::CommandQueue q;
  cl::Program prog;
  bool ok = false;
  std::string why;
};

inline std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// First OpenCL device, with tests/numerics/num_probe.cl built once (-cl-std=CL1.2, the kernels/
// include root; no fast-math flags, as the renderer builds them).
inline Cl& cl_env() {
  static Cl c = [] {
    Cl e;
    std::vector<cl::Platform> ps;
    try {
      cl::Platform::get(&ps);
    } catch (const cl::Error&) {
      e.why = "no OpenCL platform";
      return e;
    }
    for (auto& p : ps) {
      std::vector<cl::Device> ds;
      try {
        p.getDevices(CL_DEVICE_TYPE_ALL, &ds);
      } catch (const cl::Error&) {
        continue;
      }
      if (ds.empty()) continue;
      e.dev = ds[0];
      e.ctx = cl::Context(e.dev);
      e.q = cl::CommandQueue(e.ctx, e.dev);
      std::string src = read_text(std::string(SPMMRT_SOURCE_DIR) + "/tests/numerics/num_probe.cl");
      e.prog = cl::Program(e.ctx, src);
      // PoCL splits the option string at spaces without unquoting: the path is passed bare.
      std::string opts = std::string("-cl-std=CL1.2 -I ") + SPMMRT_SOURCE_DIR + "/kernels -DSPMM_NPCA=8";
      try {
        e.prog.build({e.dev}, opts.c_str());
      } catch (const cl::Error&) {
        e.why = "build failed:\n" + e.prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(e.dev);
        return e;
      }
      e.ok = true;
      return e;
    }
    e.why = "no OpenCL device";
    return e;
  }();
  return c;
}

template <class T>
cl::Buffer upload(const std::vector<T>& v) {
  Cl& c = cl_env();
  return cl::Buffer(c.ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, sizeof(T) * std::max<size_t>(v.size(), 1),
                    const_cast<T*>(v.data()));
}

template <class T>
std::vector<T> download(const cl::Buffer& b, size_t n) {
  std::vector<T> out(n);
  cl_env().q.enqueueReadBuffer(b, CL_TRUE, 0, sizeof(T) * n, out.data());
  return out;
}

// Sets the kernel's arguments 0, 1, ... in order.
template <class... A>
void set_args(cl::Kernel& k, const A&... a) {
  cl_uint i = 0;
  (k.setArg(i++, a), ...);
}

// Quantile by nth_element (q in [0, 1]); 0 for an empty set.
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  size_t k = std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

// The relative error of the suite (docs/NUMERICS.md, "Error measure"):
//   rel(f, d) = |f - d| / max(|d|, floor)
// with d the fp64 value of the same header on the same float inputs and floor = 1e-30 (values
// below it are float underflow territory: FLT_MIN = 1.2e-38 and the BRDFs clamp bases at 1e-30).
constexpr double kRelFloor = 1e-30;
inline double rel_err(double f, double d, double floor = kRelFloor) {
  return std::fabs(f - d) / std::max(std::fabs(d), floor);
}

inline bool finite3(float a, float b, float c) { return std::isfinite(a) && std::isfinite(b) && std::isfinite(c); }

// One row of the printed case table: "[ case ] | id | name | risk | measured | bound | ok |".
inline void print_row(const std::string& id, const std::string& name, const std::string& measured,
                      const std::string& bound, bool ok) {
  std::printf("[ case ] | %s | %s | %s | %s | %s |\n", id.c_str(), name.c_str(), measured.c_str(), bound.c_str(),
              ok ? "pass" : "FAIL");
  std::fflush(stdout);
}

inline std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

}  // namespace numtest
