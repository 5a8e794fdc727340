/* OpenCL C side of the compatibility layer (see compat.h). */
#ifndef SPMMRT_COMPAT_OPENCL_H
#define SPMMRT_COMPAT_OPENCL_H

#define SPMM_DEVICE 1
#ifndef SPMM_REAL
#define SPMM_REAL float
#endif
typedef SPMM_REAL real;

/* Force-inline small hot helpers: PoCL's inliner threshold misses some (PERFORMANCE-NOTES). */
#define SPMM_FN static inline __attribute__((always_inline))
#define SPMM_GLOBAL __global
#define SPMM_CONSTANT __constant
#define SPMM_LOCAL __local

#define m_sqrt(x) sqrt(x)
#define m_rsqrt(x) rsqrt(x)
#define m_exp(x) exp(x)
#define m_exp2(x) exp2(x)
#define m_log(x) log(x)
#define m_log2(x) log2(x)
#define m_pow(x, y) pow(x, y)
#define m_sin(x) sin(x)
#define m_cos(x) cos(x)
#define m_tan(x) tan(x)
#define m_acos(x) acos(x)
#define m_asin(x) asin(x)
#define m_atan(x) atan(x)
#define m_atan2(y, x) atan2(y, x)
#define m_fabs(x) fabs(x)
#define m_floor(x) floor(x)
#define m_ceil(x) ceil(x)
#define m_fmin(a, b) fmin(a, b)
#define m_fmax(a, b) fmax(a, b)
#define m_fma(a, b, c) fma(a, b, c)
#define m_copysign(a, b) copysign(a, b)
#define m_imin(a, b) min(a, b)
#define m_imax(a, b) max(a, b)
#define m_as_uint(x) as_uint(x)
#define m_as_float(x) as_float(x)

SPMM_FN float4 make_float4(float x, float y, float z, float w) { return (float4)(x, y, z, w); }
SPMM_FN uint4 make_uint4(uint x, uint y, uint z, uint w) { return (uint4)(x, y, z, w); }


/* Device status counters (types.h STATUS_*): the only way kernels report failures. */
SPMM_FN void status_count(SPMM_GLOBAL uint* status, uint word) { atomic_inc(&status[word]); }
/* Queue append (wavefront pipeline): returns the slot reserved in the queue. */
SPMM_FN uint queue_push(SPMM_GLOBAL uint* counter) { return atomic_inc(counter); }
SPMM_FN void status_set_first(SPMM_GLOBAL uint* status, uint word, uint value) {
  atomic_cmpxchg(&status[word], 0u, value);
}

#endif
