#pragma once
// The one list of built-in scenes ("builtin:NAME" for simulate, render, bench-plan, tests): each
// entry builds its scene (render/scenes.h) and knows the capture it is made for and the room
// around it, so simulate's defaults, truth.json and the relight layout come from the same place.
#include <string>
#include <vector>
#include "render/scene.h"

namespace pf::render {

// The capture a scene is made for: a grid of probes over the stage on the plane z = height.
struct SceneLayout {
  double x0 = -250, x1 = 250, y0 = -250, y1 = 250;
  double height = 0;
  int grid_nx = 7, grid_ny = 7;
};

struct BuiltinScene {
  std::string name;     // builtin:<name>
  std::string summary;  // one line for --list
  void (*build)(Scene*) = nullptr;
  SceneLayout layout;
  double floor_z = -100;     // the table (the room's floor): where the relight layout's ground lies
  float floor_albedo = 0.5f;
  std::string room;          // truth.json's "room" text
};

const std::vector<BuiltinScene>& builtin_scenes();
// nullptr when no scene has that name.
const BuiltinScene* find_builtin_scene(const std::string& name);
// "a | b | c" for messages and help texts.
std::string builtin_scene_names(const std::string& separator = " | ");
// The scene named by "builtin:NAME"; throws pf::Error naming the source and the known scenes.
const BuiltinScene& builtin_scene_from_source(const std::string& source);
bool is_builtin_source(const std::string& source);

}  // namespace pf::render
