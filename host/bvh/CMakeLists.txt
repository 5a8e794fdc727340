# BVH builder (binned SAH) producing the device layouts of kernels/geom/bvh.h.
add_library(spmmrt_bvh STATIC bvh.cpp bvh_stats.cpp)
target_link_libraries(spmmrt_bvh PUBLIC spmmrt_host_includes Threads::Threads
  PRIVATE spmmrt_warnings)
