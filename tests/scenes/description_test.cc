// Scene descriptions: shipped files load, the resolved form round-trips, and
// bad files are reported with file, line and key.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "scenes/description.h"
#include "scenes/generate.h"

namespace calica {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseSceneDescription(yaml, "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SceneDescription, EveryShippedSceneLoadsAndRoundTrips) {
  for (SceneKind kind : AllSceneKinds()) {
    const SceneDescription d = LoadSceneDescription(SceneKindName(kind));
    EXPECT_EQ(d.kind, kind);
    const std::string yaml = ResolvedYaml(d);
    const SceneDescription back = ParseSceneDescription(yaml, "resolved");
    EXPECT_EQ(ResolvedYaml(back), yaml) << SceneKindName(kind);
    // The shipped file holds exactly the built-in defaults (so a file with
    // only `scene: KIND` means the same scene).
    EXPECT_EQ(yaml, ResolvedYaml(DefaultSceneDescription(kind))) << SceneKindName(kind);
  }
}

// The top-level keys of a resolved description, in order.
std::vector<std::string> TopLevelKeys(const std::string& yaml) {
  std::vector<std::string> keys;
  std::istringstream lines(yaml);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty() && line[0] != ' ' && line[0] != '#') keys.push_back(line.substr(0, line.find(':')));
  return keys;
}

TEST(SceneDescription, EveryKindHasOneNameOneSectionAndItsDefaults) {
  // Each kind: a name of its own (offered by the unknown-scene errors), a
  // `scene: NAME` file that means its defaults, and one section of its own
  // after the common ones, which no other kind accepts.
  const std::vector<std::string> common = {"scene", "road", "ego", "light", "rig"};
  std::set<std::string> names, sections;
  const std::string unknown_name = ErrorOf("scene: forest\n");
  std::string unknown_cli;
  try {
    LoadSceneDescription("forest");
  } catch (const ConfigError& e) {
    unknown_cli = e.what();
  }
  for (SceneKind kind : AllSceneKinds()) {
    const std::string name = SceneKindName(kind);
    SCOPED_TRACE(name);
    EXPECT_TRUE(names.insert(name).second);
    EXPECT_NE(unknown_name.find(name), std::string::npos) << unknown_name;
    EXPECT_NE(unknown_cli.find(name), std::string::npos) << unknown_cli;
    const SceneDescription bare = ParseSceneDescription("scene: " + name + "\n", "bare.yaml");
    EXPECT_EQ(bare.kind, kind);
    const std::string yaml = ResolvedYaml(bare);
    EXPECT_EQ(yaml, ResolvedYaml(DefaultSceneDescription(kind)));
    std::vector<std::string> keys = TopLevelKeys(yaml);
    ASSERT_EQ(keys.size(), common.size() + 1) << yaml;
    EXPECT_EQ(std::vector<std::string>(keys.begin(), keys.end() - 1), common);
    EXPECT_TRUE(sections.insert(keys.back()).second) << "section " << keys.back() << " shared";
    // The ego drives a finite, non-negative time.
    const double duration = EgoDriveDuration(bare);
    EXPECT_TRUE(std::isfinite(duration) && duration >= 0.0) << duration;
  }
  // A kind's section in another kind's file is an unknown key.
  for (SceneKind kind : AllSceneKinds()) {
    for (const std::string& section : sections) {
      const std::string own = TopLevelKeys(ResolvedYaml(DefaultSceneDescription(kind))).back();
      if (section == own) continue;
      const std::string e = ErrorOf("scene: " + std::string(SceneKindName(kind)) + "\n" + section + ": {}\n");
      EXPECT_NE(e.find("key '" + section + "': unknown key"), std::string::npos) << e;
    }
  }
}

TEST(SceneDescription, TunnelWallDrivesToItsStopDistance) {
  // The drive ends stop_distance_m before the wall; the other kinds drive the road.
  SceneDescription d = DefaultSceneDescription(SceneKind::kTunnelWall);
  d.ego.start_x_m = 5.0;
  EXPECT_DOUBLE_EQ(EgoDriveDuration(d),
                   (d.tunnel_wall.wall_distance_m - d.tunnel_wall.stop_distance_m - 5.0) / d.ego.speed_mps);
  const SceneDescription city = DefaultSceneDescription(SceneKind::kCity);
  EXPECT_DOUBLE_EQ(EgoDriveDuration(city), city.road.length_m / city.ego.speed_mps);
}

TEST(SceneDescription, OverridesApplyAndKeepTheRest) {
  const SceneDescription d = ParseSceneDescription(
      "scene: highway\nroad:\n  length_m: 300\nego:\n  speed_mps: 30\nhighway:\n  guard_rails: false\n", "x.yaml");
  EXPECT_EQ(d.kind, SceneKind::kHighway);
  EXPECT_DOUBLE_EQ(d.road.length_m, 300.0);
  EXPECT_DOUBLE_EQ(d.ego.speed_mps, 30.0);
  EXPECT_FALSE(d.highway.guard_rails);
  EXPECT_EQ(d.road.lanes_per_direction, DefaultSceneDescription(SceneKind::kHighway).road.lanes_per_direction);
}

TEST(SceneDescription, RigIsReadIncludingTheta0) {
  const SceneDescription d = ParseSceneDescription(
      "scene: city\nrig:\n  lidar: vlp16\n  camera: {f: 900, xi: 0.3}\n"
      "  cam_from_lidar: {q: [1, 0, 0, 0], t: [0, 0.1, 0]}\n",
      "x.yaml");
  EXPECT_EQ(d.rig.lidar, "vlp16");
  EXPECT_DOUBLE_EQ(d.rig.theta0.f, 900.0);
  EXPECT_DOUBLE_EQ(d.rig.theta0.xi, 0.3);
  EXPECT_DOUBLE_EQ(d.rig.theta0.cam_from_lidar.translation.y(), 0.1);
}

TEST(SceneDescription, UnknownKeyNamesFileLineAndKey) {
  const std::string e = ErrorOf("scene: city\ncity:\n  building_height_max_m: 20\n  window_colour: red\n");
  EXPECT_NE(e.find("test.yaml:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("city.window_colour"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
}

TEST(SceneDescription, SectionOfAnotherKindIsUnknown) {
  const std::string e = ErrorOf("scene: city\nhighway:\n  guard_rails: true\n");
  EXPECT_NE(e.find("test.yaml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("'highway'"), std::string::npos) << e;
}

TEST(SceneDescription, BadValuesNameFileLineAndKey) {
  std::string e = ErrorOf("scene: city\nroad:\n  lanes_per_direction: 2\n  length_m: -5\n");
  EXPECT_NE(e.find("test.yaml:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("road.length_m"), std::string::npos) << e;
  EXPECT_NE(e.find("outside"), std::string::npos) << e;
  e = ErrorOf("scene: city\nego:\n  speed_mps: fast\n");
  EXPECT_NE(e.find("test.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("ego.speed_mps"), std::string::npos) << e;
  e = ErrorOf("scene: city\ncity:\n  facade_texture: marble\n");
  EXPECT_NE(e.find("city.facade_texture"), std::string::npos) << e;
  // A range that depends on another key: max below min.
  e = ErrorOf("scene: city\ncity:\n  building_height_min_m: 20\n  building_height_max_m: 10\n");
  EXPECT_NE(e.find("test.yaml:4:"), std::string::npos) << e;
  // ... and a default that falls outside a range set by another key (fuzz_scene_yaml:
  // a 9 m lot kept the 13 m default house, and the resolved YAML did not read back).
  e = ErrorOf("scene: residential\nresidential:\n  lot_width_m: 9.0\n");
  EXPECT_NE(e.find("test.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("residential.house_width_max_m': default 13 outside [8, 9]: set it"), std::string::npos) << e;
  EXPECT_NO_THROW(ParseSceneDescription("scene: residential\nresidential:\n  lot_width_m: 9.0\n  house_width_max_m: 8.5\n", "ok.yaml"));
  // The ego lane must exist.
  e = ErrorOf("scene: city\nego:\n  lane: 1\n");
  EXPECT_NE(e.find("ego.lane"), std::string::npos) << e;
  // A non-unit quaternion.
  e = ErrorOf("scene: city\nrig:\n  cam_from_lidar: {q: [1, 1, 0, 0]}\n");
  EXPECT_NE(e.find("rig.cam_from_lidar.q"), std::string::npos) << e;
  // Unknown kind and YAML syntax errors.
  e = ErrorOf("scene: forest\n");
  EXPECT_NE(e.find("test.yaml:1:"), std::string::npos) << e;
  e = ErrorOf("scene: city\nroad: [unclosed\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos) << e;
  // A spacing that would build millions of objects (1e-9 m: 7 GB, then
  // bad_alloc): 0 (off) or at least 2 m for trees, 5 m for poles.
  e = ErrorOf("scene: city\ncity:\n  tree_spacing_m: 1e-9\n");
  EXPECT_NE(e.find("test.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("city.tree_spacing_m"), std::string::npos) << e;
  e = ErrorOf("scene: highway\nhighway:\n  pole_spacing_m: 0.5\n");
  EXPECT_NE(e.find("highway.pole_spacing_m"), std::string::npos) << e;
  EXPECT_NO_THROW(ParseSceneDescription("scene: city\ncity:\n  tree_spacing_m: 0\n  pole_spacing_m: 0\n", "t.yaml"));
  // A key twice in one map (yaml-cpp would keep both and read the first).
  e = ErrorOf("scene: city\nroad:\n  length_m: 100\n  length_m: 200\n");
  EXPECT_NE(e.find("test.yaml:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("road.length_m': duplicate key"), std::string::npos) << e;
  // Deep nesting (fuzz_suite_yaml: a walk that took seconds) and an alias
  // "billion laughs" (10^9 nodes from 200 bytes) are refused quickly.
  e = ErrorOf("scene: city\nroad: " + std::string(100, '[') + std::string(100, ']') + "\n");
  EXPECT_NE(e.find("too deep or too large"), std::string::npos) << e;
  std::string laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n";
  for (char c = 'b'; c <= 'i'; ++c)
    laughs += std::string(1, c) + ": &" + c + " [*" + char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) + ", *" +
              char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) + ", *" + char(c - 1) +
              ", *" + char(c - 1) + ", *" + char(c - 1) + "]\n";
  e = ErrorOf("scene: city\n" + laughs);
  EXPECT_NE(e.find("too deep or too large"), std::string::npos) << e;
  // The camera's xi within the model's domain.
  e = ErrorOf("scene: city\nrig:\n  camera: {xi: 5}\n");
  EXPECT_NE(e.find("rig.camera.xi"), std::string::npos) << e;
}

TEST(SceneDescription, UnknownNameAndMissingFile) {
  EXPECT_THROW(LoadSceneDescription("forest"), ConfigError);
  try {
    LoadSceneDescription("/nonexistent/scene.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "/nonexistent/scene.yaml");
  }
}

}  // namespace
}  // namespace calica
