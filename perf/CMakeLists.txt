# Benchmarks and peer comparisons. One executable per tool; shared helpers (mesh loading for
# benchmarks, the ray dump format) live in spmmrt_perf_util. Embree 3 is used here only.
set(SPMMRT_PERF_SHARED_SCENES "${CMAKE_SOURCE_DIR}/../shared/scenes")

add_library(spmmrt_perf_util STATIC perf_util.cpp)
target_link_libraries(spmmrt_perf_util PUBLIC spmmrt_host_includes PRIVATE spmmrt_warnings spmmrt_scene)

function(spmmrt_perf_tool name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE spmmrt_perf_util spmmrt_bvh spmmrt_warnings CLI11::CLI11
    nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE SPMMRT_SHARED_SCENES="${SPMMRT_PERF_SHARED_SCENES}"
    SPMMRT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endfunction()

# perf/bvh_bench: BVH build time, Mtris/s, bytes/triangle, SAH cost (JSON).
spmmrt_perf_tool(bvh_bench bvh_bench.cpp)

# perf/embree_compare: spmmrt traversal on PoCL vs Embree 3 (JSON); needs Embree 3.
find_package(embree 3 QUIET)
if(embree_FOUND)
  spmmrt_perf_tool(embree_compare embree_compare.cpp)
  target_link_libraries(embree_compare PRIVATE embree OpenCL::OpenCL Threads::Threads spmmrt_bench spmmrt_cl)
else()
  message(STATUS "spmmrt: Embree 3 not found, perf/embree_compare is not built")
endif()

# perf/render_bench: ms per frame and Mrays/s per ray kind, built-in and shared scenes (JSON).
spmmrt_perf_tool(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE spmmrt_render)

# perf/hoist_bench: SPMM light-independent work hoisted out of the light loop vs not, 1..16
# point lights, plus the Lambertian twin to isolate the SPMM part (docs/perf/HOIST-AND-SLOTS.md).
spmmrt_perf_tool(hoist_bench hoist_bench.cpp)
target_link_libraries(hoist_bench PRIVATE spmmrt_render spmmrt_bench spmmrt_report)

# perf/slots_bench: slot weights by grid search vs hemicube tables on the device, error against
# a host double oracle, table memory, and the end-to-end frame time (docs/perf/HOIST-AND-SLOTS.md).
spmmrt_perf_tool(slots_bench slots_bench.cpp)
target_link_libraries(slots_bench PRIVATE spmmrt_render spmmrt_spmm spmmrt_bench OpenCL::OpenCL)
