add_library(spmmrt_render STATIC
  variant.cpp
  device_scene.cpp
  renderer.cpp
  wavefront.cpp
  reference.cpp
  spmm_binding.cpp
  scene_options.cpp
  pick.cpp
)
target_link_libraries(spmmrt_render PUBLIC spmmrt_cl spmmrt_scene spmmrt_bvh spmmrt_image spmmrt_spmm spmmrt_host_includes
  nlohmann_json::nlohmann_json CLI11::CLI11 PRIVATE spmmrt_warnings)
