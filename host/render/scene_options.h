// Options shared by the commands that render a scene interactively or not (`render`, `view`):
// the scene and its SPMM bindings, the render settings, the device. One definition of each
// option, its parsing and the scene set-up.
#pragma once

#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <vector>

#include "cl/device.h"
#include "render/renderer.h"
#include "scene/scene.h"
#include "spmm/material.h"

namespace spmmrt {

struct SceneOptions {
  std::string scene;                   // empty: the built-in Cornell box (with SPMM boxes)
  std::vector<std::string> materials;  // NAME_OR_INDEX=FILE.spmm[:uv_scale]
  bool plain_builtin = false;          // built-in scene without its SPMM materials
  std::string spmm_tables = "auto";    // auto / buffers / images
  bool hemicube = false;
  std::string pipeline = "auto";       // mega / wavefront / auto
  double bvh_merge_ratio = -1;        // Wide8 leaf merging (RenderSettings::bvh_merge_ratio); < 0 = default
  std::string res = "512x512";
  uint32_t seed = 0;
  int camera = -1;
  std::string device, kernel_dir;
  bool no_ao = false;
  float ao_radius = -1, ambient = 0.2f;
  int max_depth = 4;
  int npca = -1;
  bool no_residual = false;
  bool quiet = false;
};

// Registers the shared options on a subcommand.
void add_scene_options(CLI::App* cmd, SceneOptions& o);

// Parses "512x384"; throws InputError naming the option.
void parse_resolution(const std::string& s, int* w, int* h);

RenderSettings render_settings(const SceneOptions& o);

struct LoadedScene {
  Scene scene;
  std::vector<spmm::Material> spmms;  // indexed by Scene::materials[i].spmm
};
// Loads the scene (or the built-in one with its SPMM presets) and binds the SPMM files of the
// glTF extension and of --material; prints the loader's warnings unless quiet.
LoadedScene load_scene(const SceneOptions& o);

// The OpenCL device of --device / SPMMRT_DEVICE, with --kernel-dir and --quiet applied.
std::unique_ptr<clx::Context> open_device(const SceneOptions& o);

}  // namespace spmmrt
