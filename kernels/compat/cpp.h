/* C++ side of the compatibility layer (see compat.h): the host reference build of the kernel
 * bodies. Types and builtins that OpenCL C has and C++ lacks are defined here, nothing else. */
#ifndef SPMMRT_COMPAT_CPP_H
#define SPMMRT_COMPAT_CPP_H

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#define SPMM_HOST 1
#ifndef SPMM_REAL
#define SPMM_REAL float
#endif
typedef SPMM_REAL real;

#define SPMM_FN static inline
#define SPMM_GLOBAL
#define SPMM_CONSTANT
#define SPMM_LOCAL

typedef unsigned int uint;
typedef unsigned short ushort;
typedef unsigned char uchar;

/* 16-byte aligned 4-vectors with the same size and alignment as cl_float4 / cl_uint4. */
struct alignas(16) float4 { float x, y, z, w; };
struct alignas(16) uint4 { uint x, y, z, w; };
struct alignas(16) int4 { int x, y, z, w; };
struct alignas(8) float2 { float x, y; };
static_assert(sizeof(float4) == 16 && alignof(float4) == 16, "float4 layout");
static_assert(sizeof(uint4) == 16 && alignof(uint4) == 16, "uint4 layout");

SPMM_FN float4 make_float4(float x, float y, float z, float w) { return float4{x, y, z, w}; }
SPMM_FN uint4 make_uint4(uint x, uint y, uint z, uint w) { return uint4{x, y, z, w}; }

#define m_sqrt(x) std::sqrt(x)
#define m_rsqrt(x) ((real)1 / std::sqrt(x))
#define m_exp(x) std::exp(x)
#define m_exp2(x) std::exp2(x)
#define m_log(x) std::log(x)
#define m_log2(x) std::log2(x)
#define m_pow(x, y) std::pow(x, y)
#define m_sin(x) std::sin(x)
#define m_cos(x) std::cos(x)
#define m_tan(x) std::tan(x)
#define m_acos(x) std::acos(x)
#define m_asin(x) std::asin(x)
#define m_atan(x) std::atan(x)
#define m_atan2(y, x) std::atan2(y, x)
#define m_fabs(x) std::fabs(x)
#define m_floor(x) std::floor(x)
#define m_ceil(x) std::ceil(x)
#define m_fmin(a, b) std::fmin(a, b)
#define m_fmax(a, b) std::fmax(a, b)
#define m_fma(a, b, c) std::fma(a, b, c)
#define m_copysign(a, b) std::copysign(a, b)
#define m_imin(a, b) std::min(a, b)
#define m_imax(a, b) std::max(a, b)

static inline uint m_as_uint(float f) { uint u; std::memcpy(&u, &f, 4); return u; }
static inline float m_as_float(uint u) { float f; std::memcpy(&f, &u, 4); return f; }


static inline uint queue_push(uint* counter) { return __atomic_fetch_add(counter, 1u, __ATOMIC_RELAXED); }
static inline void status_count(uint* status, uint word) { __atomic_fetch_add(&status[word], 1u, __ATOMIC_RELAXED); }
static inline void status_set_first(uint* status, uint word, uint value) {
  uint expected = 0u;
  __atomic_compare_exchange_n(&status[word], &expected, value, false, __ATOMIC_RELAXED, __ATOMIC_RELAXED);
}

#endif
