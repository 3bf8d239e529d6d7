// Internal to scenes/: the scene-kind table, one row per SceneKind. Every
// per-kind decision of scenes/ (name, YAML section, defaults, generator,
// drive length) is a column here; description.cc and generate.cc only look
// rows up.
//
// Adding a scene kind is one row plus one test:
//   scenes/description.h       the SceneKind value (at the end), its Params
//                              struct and its member of SceneDescription;
//   scenes/scene_kinds.cc      its Visit function (keys, ranges), its
//                              overrides of the common defaults, its row in
//                              kSceneKinds (in enum order);
//   scenes/<kind>.cc           its generator, declared in scenes/generators.h
//                              and listed in scenes/CMakeLists.txt;
//   assets/scenes/<name>.yaml  ResolvedYaml() of its defaults (what
//                              `--scene NAME` loads; description_test checks
//                              that file and the defaults agree);
//   tests/scenes/generate_test.cc  a test of the kind's defining geometry (the
//                              AllSceneKinds() loops of description_test,
//                              generate_test and render_test cover the rest).
#pragma once

#include <cstdint>
#include <vector>

#include "scenes/description.h"
#include "scenes/scene.h"

namespace calica::yaml_fields {
class Reader;
class Writer;
}  // namespace calica::yaml_fields

namespace calica::scenes_internal {

struct SceneKindRow {
  SceneKind kind;
  const char* name;     // `scene:` value, --scene name, assets/scenes/<name>.yaml
  const char* section;  // YAML key of the kind's own parameters
  // The kind's section (inside `section`), read onto defaults and written
  // back: the two instantiations of one Visit function.
  void (*read)(yaml_fields::Reader& v, SceneDescription& d);
  void (*write)(yaml_fields::Writer& v, SceneDescription& d);
  // Overrides of the common defaults (DefaultSceneDescription) for this kind.
  void (*set_defaults)(SceneDescription& d);
  Scene (*generate)(const SceneDescription& d, uint64_t seed);
  // How far the ego drives before it stops [m].
  double (*drive_length_m)(const SceneDescription& d);
};

// Every row, in SceneKind order.
const std::vector<SceneKindRow>& SceneKindTable();
const SceneKindRow& SceneKindRowOf(SceneKind kind);

// The kind's section read or written, by the visitor's type.
void VisitKindSection(yaml_fields::Reader& v, SceneDescription& d);
void VisitKindSection(yaml_fields::Writer& v, SceneDescription& d);

}  // namespace calica::scenes_internal
