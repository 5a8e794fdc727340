# Numerical stability suite (label numerics, issue 4 "Numerical stability"): stiff and extreme
# cases, each float on PoCL against an fp64 host evaluation of the same kernel-body headers.
# docs/NUMERICS.md tabulates the cases and the numbers these tests print.
spmmrt_add_test(test_numerics_brdf SOURCES test_brdf_numerics.cpp
  LIBS spmmrt_kernel_headers spmmrt_host_includes OpenCL::OpenCL OpenCL::HeadersCpp LABELS numerics)
spmmrt_add_test(test_numerics_spmm SOURCES test_spmm_numerics.cpp
  LIBS spmmrt_spmm OpenCL::OpenCL OpenCL::HeadersCpp LABELS numerics)
spmmrt_add_test(test_numerics_render SOURCES test_render_numerics.cpp LIBS spmmrt_render LABELS numerics)
spmmrt_add_test(test_numerics_geom SOURCES test_geom_numerics.cpp
  LIBS spmmrt_bvh OpenCL::OpenCL OpenCL::HeadersCpp LABELS numerics)
spmmrt_add_test(test_numerics_accum SOURCES test_accum_numerics.cpp LIBS spmmrt_render LABELS numerics)
spmmrt_add_test(test_numerics_trig SOURCES test_trig_numerics.cpp trig_float.cpp
  LIBS spmmrt_kernel_headers spmmrt_host_includes OpenCL::OpenCL OpenCL::HeadersCpp LABELS numerics)
