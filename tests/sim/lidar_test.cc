// Lidar model on analytic scenes. Truth comes from the documented firing
// geometry (lidar_model.h: azimuth(c) = pi - 2 pi (c + 0.5) / N, time
// offset -azimuth / (2 pi f)) and plane / box equations, not from the
// simulator's own code paths.
#include "sim/lidar.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "core/error.h"
#include "tests/sim/analytic_scenes.h"

namespace calica {
namespace {

using testing::BoxMesh;
using testing::EmptyScene;
using testing::FlatMaterial;
using testing::WallMesh;

Eigen::Vector3d LaserDirection(const LidarModel& m, int laser, int column) {
  const double a = M_PI - 2.0 * M_PI * (column + 0.5) / m.columns_per_revolution + m.lasers[laser].azimuth_offset_rad;
  const double e = m.lasers[laser].elevation_rad;
  return Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
}

LidarOptions NoiseOff() {
  LidarOptions o;
  o.noise = false;
  return o;
}

TEST(LidarModel, ShippedTablesLoad) {
  const LidarModel hdl64 = LidarModelByName("hdl64e");
  ASSERT_EQ(hdl64.lasers.size(), 64u);
  double max_e = -10, min_e = 10;
  for (const auto& l : hdl64.lasers) max_e = std::max(max_e, l.elevation_rad), min_e = std::min(min_e, l.elevation_rad);
  // KITTI: +2.0 .. -24.8 deg (26.8 deg field of view).
  EXPECT_NEAR(max_e * 180 / M_PI, 2.0, 1e-3);
  EXPECT_NEAR(min_e * 180 / M_PI, -24.8, 1e-3);
  // Not uniform: the upper block is denser than the lower one.
  const double upper_step = hdl64.lasers[0].elevation_rad - hdl64.lasers[1].elevation_rad;
  const double lower_step = hdl64.lasers[62].elevation_rad - hdl64.lasers[63].elevation_rad;
  EXPECT_GT(lower_step, 1.4 * upper_step);
  // ~0.08-0.09 deg azimuth step at 10 Hz; 133 344 rays per sweep (documented).
  const double step_deg = 360.0 / hdl64.columns_per_revolution;
  EXPECT_GT(step_deg, 0.08);
  EXPECT_LT(step_deg, 0.09);
  EXPECT_EQ(hdl64.rotation_hz, 10.0);
  EXPECT_EQ(hdl64.max_range_m, 120.0);
  EXPECT_EQ(hdl64.NumRaysPerSweep(), 133344);
  EXPECT_EQ(LidarModelByName("vlp16").lasers.size(), 16u);
  EXPECT_EQ(LidarModelByName("hdl32e").lasers.size(), 32u);
  EXPECT_EQ(LidarModelByName("os1_128").lasers.size(), 128u);
}

TEST(LidarModel, BadTablesNameFileAndLine) {
  const std::string path = std::string(CALICA_BINARY_DIR) + "/bad_lidar_table.yaml";
  {
    std::ofstream out(path);
    out << "name: bad\nrotation_hz: 10\ncolumns_per_revolution: 100\nmax_range_m: 50\nlasers:\n  - [1.0, 0.0]\n";
  }
  try {
    LoadLidarModel(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), path);
    EXPECT_EQ(e.location(), "line 6");
  }
  {
    std::ofstream out(path);
    out << "name: bad\nrotation_hz: 10\ncolumns_per_revolution: 100\nmax_range_m: 50\nlasers:\n  - [95.0, 0.0, 0]\n";
  }
  EXPECT_THROW(LoadLidarModel(path), InputError);  // elevation out of range
  EXPECT_THROW(LidarModelByName("no_such_lidar"), InputError);
  // The keys are a field list (core/yaml_fields.h): a required key missing,
  // a misspelt one and a mistyped one are named with their line.
  const std::string table = "name: bad\nrotation_hz: 10\ncolumns_per_revolution: 100\nmax_range_m: 50\n";
  auto error_of = [&](const std::string& text) {
    std::ofstream(path) << text;
    try {
      LoadLidarModel(path);
    } catch (const InputError& e) {
      EXPECT_EQ(e.path(), path);
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of(table).find("key 'lasers': missing"), std::string::npos);
  EXPECT_NE(error_of(table + "detection: {min_energy: 1e-6, retro_gian: 2}\nlasers:\n  - [1.0, 0.0, 0]\n")
                .find(":5: key 'detection.retro_gian': unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(table + "blocks: two\nlasers:\n  - [1.0, 0.0, 0]\n").find(":5: key 'blocks': expected a number"),
            std::string::npos);
  {
    std::ofstream(path) << table << "min_range_m: 0.5\ndetection: {random_dropout: 0.01}\nlasers:\n  - [1.5, -0.25, 0]\n";
  }
  const LidarModel ok = LoadLidarModel(path);
  EXPECT_EQ(ok.name, "bad");
  EXPECT_EQ(ok.columns_per_revolution, 100);
  EXPECT_EQ(ok.min_range_m, 0.5);
  EXPECT_EQ(ok.random_dropout, 0.01);
  EXPECT_EQ(ok.retro_gain, LidarModel().retro_gain);  // not given: the default
  ASSERT_EQ(ok.lasers.size(), 1u);
  EXPECT_DOUBLE_EQ(ok.lasers[0].elevation_rad, 1.5 * M_PI / 180.0);
  std::remove(path.c_str());
}

TEST(Lidar, PlaneRangesEqualTruthWithoutNoise) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(10.0f, 100.0f, 0, 1));
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const LidarSweep sweep = lidar.Simulate(0, NoiseOff());
  const LidarModel& m = lidar.model();
  long expected_facing = 0;  // rays that meet the wall at <= 60 deg incidence
  for (int c = 0; c < m.columns_per_revolution; ++c)
    for (int l = 0; l < 64; ++l)
      if (m.lasers[l].block == c % 2 && LaserDirection(m, l, c).x() >= 0.5) ++expected_facing;
  long facing = 0;
  for (size_t i = 0; i < sweep.points.size(); ++i) {
    const Eigen::Vector3d d = LaserDirection(m, sweep.laser[i], sweep.column[i]);
    const Eigen::Vector3d p(sweep.points[i][0], sweep.points[i][1], sweep.points[i][2]);
    // Truth: range 10 / d_x along d. 1e-4 m (the simulator's accuracy contract): float output storage
    // (< 1e-5 m at 120 m) plus double re-intersection leave far less.
    ASSERT_NEAR(p.norm(), 10.0 / d.x(), 1e-4) << "laser " << sweep.laser[i] << " column " << sweep.column[i];
    ASSERT_LT((p - p.norm() * d).norm(), 1e-4);
    if (d.x() >= 0.5) ++facing;
  }
  EXPECT_EQ(facing, expected_facing);
  EXPECT_GT(expected_facing, 40000);
  EXPECT_EQ(sweep.num_rays, 133344);
  EXPECT_EQ(static_cast<long>(sweep.points.size()) + sweep.num_no_hit + sweep.num_self_hits + sweep.num_too_close +
                sweep.num_low_energy + sweep.num_random_dropouts,
            sweep.num_rays);
}

TEST(Lidar, PlaneRangeNoiseFollowsTheModel) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(10.0f, 100.0f, 0, 1));
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  LidarOptions options;
  options.seed = 11;
  const LidarSweep sweep = lidar.Simulate(3, options);
  const LidarModel& m = lidar.model();
  double sum = 0, sum2 = 0;
  for (size_t i = 0; i < sweep.points.size(); ++i) {
    const Eigen::Vector3d d = LaserDirection(m, sweep.laser[i], sweep.column[i]);
    const Eigen::Vector3d p(sweep.points[i][0], sweep.points[i][1], sweep.points[i][2]);
    const double e = p.norm() - 10.0 / d.x();
    sum += e;
    sum2 += e * e;
  }
  const double n = static_cast<double>(sweep.points.size());
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // N ~ 6e4: the standard error of the mean is 0.02 / sqrt(N) ~ 8e-5 m, of the
  // standard deviation 0.02 / sqrt(2N) ~ 6e-5 m; 5 standard errors each.
  EXPECT_NEAR(mean, 0.0, 5 * 0.02 / std::sqrt(n));
  EXPECT_NEAR(sd, 0.02, 5 * 0.02 / std::sqrt(2 * n));
  // Random drop-out 0.2% of detectable returns: binomial, 5 sigma.
  const double detectable = n + sweep.num_random_dropouts;
  EXPECT_NEAR(sweep.num_random_dropouts, 0.002 * detectable, 5 * std::sqrt(0.002 * detectable));
}

TEST(Lidar, ClosedBoxGivesEveryRayAReturn) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(BoxMesh({-15, -12, -3}, {20, 14, 6}, 0, 1));
  const EmbreeScene embree(scene);
  for (const char* name : {"hdl64e", "vlp16", "hdl32e", "os1_128"}) {
    const LidarSimulator lidar(embree, LidarModelByName(name));
    const LidarSweep sweep = lidar.Simulate(0, NoiseOff());
    EXPECT_EQ(sweep.num_no_hit, 0) << name;
    EXPECT_EQ(static_cast<long>(sweep.points.size()), sweep.num_rays) << name;
    EXPECT_EQ(sweep.num_rays, lidar.model().NumRaysPerSweep()) << name;
  }
}

TEST(Lidar, SkyGivesNoReturn) {
  const Scene scene = EmptyScene();
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const LidarSweep sweep = lidar.Simulate(0, LidarOptions());
  EXPECT_TRUE(sweep.points.empty());
  EXPECT_EQ(sweep.num_no_hit, sweep.num_rays);
}

TEST(Lidar, SelfHitsInsideTheEgoBoxAreDropped) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(BoxMesh({-100, -100, -1.83f}, {100, 100, -1.73f}, 0, 1));  // road 1.73 m below
  scene.ego_box_min = Eigen::Vector3f(-2.7f, -0.9f, -1.75f);
  scene.ego_box_max = Eigen::Vector3f(1.2f, 0.9f, -0.05f);
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const LidarSweep sweep = lidar.Simulate(0, NoiseOff());
  // No output point lies inside the ego box.
  for (const auto& p : sweep.points) {
    const bool inside = p[0] >= -2.7f && p[0] <= 1.2f && p[1] >= -0.9f && p[1] <= 0.9f && p[2] >= -1.75f && p[2] <= -0.05f;
    EXPECT_FALSE(inside);
  }
  // A bonnet-high slab ahead, inside the box: every ray that hits it is a self-hit.
  scene.meshes.push_back(BoxMesh({0.3f, -0.8f, -0.6f}, {1.1f, 0.8f, -0.5f}, 0, 2));
  const EmbreeScene embree2(scene);
  const LidarSimulator lidar2(embree2, LidarModelByName("hdl64e"));
  const LidarSweep sweep2 = lidar2.Simulate(0, NoiseOff());
  EXPECT_GT(sweep2.num_self_hits, 100);
  for (const auto& p : sweep2.points) {
    const bool inside = p[0] >= -2.7f && p[0] <= 1.2f && p[1] >= -0.9f && p[1] <= 0.9f && p[2] >= -1.75f && p[2] <= -0.05f;
    EXPECT_FALSE(inside);
  }
}

TEST(Lidar, LowEnergyReturnsDropOut) {
  // A dark (rho 0.05) wall: detectable iff 0.05 cos / r^2 >= 4e-6, i.e. at
  // normal incidence up to r = 111.8 m. At 100 m the straight-ahead rays return,
  // at 115 m none does.
  for (float x0 : {100.0f, 115.0f}) {
    Scene scene = EmptyScene();
    scene.materials[0] = FlatMaterial(Eigen::Vector3f(0.1f, 0.1f, 0.1f), 0.05f);
    scene.meshes.push_back(WallMesh(x0, 300.0f, 0, 1));
    const EmbreeScene embree(scene);
    const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
    const LidarSweep sweep = lidar.Simulate(0, NoiseOff());
    if (x0 < 110) {
      EXPECT_GT(sweep.points.size(), 0u);
    } else {
      EXPECT_EQ(sweep.points.size(), 0u);
      EXPECT_GT(sweep.num_low_energy, 0);
    }
  }
}

TEST(Lidar, ReflectanceFollowsIncidenceAndRetroReflection) {
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(10.0f, 100.0f, 0, 1));
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const LidarModel& m = lidar.model();
  const LidarSweep sweep = lidar.Simulate(0, NoiseOff());
  int checked = 0;
  for (size_t i = 0; i < sweep.points.size(); ++i) {
    const Eigen::Vector3d d = LaserDirection(m, sweep.laser[i], sweep.column[i]);
    const double r = 10.0 / d.x();
    // reflectance = rho cos(incidence) exp(-attenuation r); cos = d_x here.
    EXPECT_NEAR(sweep.points[i][3], 0.8 * d.x() * std::exp(-m.attenuation_per_m * r), 1e-5);
    ++checked;
  }
  EXPECT_GT(checked, 1000);
  // Retro-reflective paint at 60 deg incidence returns more than diffuse paint
  // of the same rho at normal incidence: min(1, 3 * 0.3) * 0.5^0.2 = 0.78 > 0.3.
  scene.materials[0].lidar_reflectivity = 0.3f;
  scene.materials[0].retroreflective = true;
  const EmbreeScene embree2(scene);
  const LidarSimulator lidar2(embree2, LidarModelByName("hdl64e"));
  const LidarSweep retro = lidar2.Simulate(0, NoiseOff());
  for (size_t i = 0; i < retro.points.size(); ++i) {
    const Eigen::Vector3d d = LaserDirection(m, retro.laser[i], retro.column[i]);
    EXPECT_NEAR(retro.points[i][3], 0.9 * std::pow(d.x(), 0.2) * std::exp(-m.attenuation_per_m * 10.0 / d.x()), 1e-5);
  }
}

TEST(Lidar, EgoMotionIsCompensatedByDefaultAndRawOnRequest) {
  // Ego drives +x at 20 m/s towards a wall at world x = 30; frame 1 has
  // reference time 0.1 s (ego at x = 2). A column fired at offset dt sees the
  // wall at lidar-frame x = 30 - 20 (0.1 + dt).
  Scene scene = EmptyScene();
  scene.meshes.push_back(WallMesh(30.0f, 100.0f, 0, 1));
  scene.trajectory.times_s = {0.0, 1.0};
  scene.trajectory.world_from_lidar = {Rigid3d(), Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(20, 0, 0))};
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const LidarModel& m = lidar.model();
  const LidarSweep comp = lidar.Simulate(1, NoiseOff());
  ASSERT_GT(comp.points.size(), 1000u);
  EXPECT_TRUE(comp.motion_compensated);
  EXPECT_DOUBLE_EQ(comp.time_s, 0.1);
  for (size_t i = 0; i < comp.points.size(); ++i) {
    // Compensated: the wall is a plane x = 28 in the reference frame (1e-4 m
    // as the static plane test, plus float rounding of 28 m).
    ASSERT_NEAR(comp.points[i][0], 28.0, 1e-4);
    const double az = M_PI - 2 * M_PI * (comp.column[i] + 0.5) / m.columns_per_revolution;
    ASSERT_NEAR(comp.time_offset_s[i], -az / (2 * M_PI * 10.0), 1e-7);
  }
  LidarOptions raw_options = NoiseOff();
  raw_options.motion_compensation = false;
  const LidarSweep raw = lidar.Simulate(1, raw_options);
  ASSERT_EQ(raw.points.size(), comp.points.size());
  double max_shift = 0;
  for (size_t i = 0; i < raw.points.size(); ++i) {
    ASSERT_NEAR(raw.points[i][0], 30.0 - 20.0 * (0.1 + raw.time_offset_s[i]), 1e-4);
    max_shift = std::max(max_shift, std::abs(raw.points[i][0] - 28.0));
  }
  // Columns up to +-80 deg from forward reach the wall: dt up to 0.022 s -> 0.44 m.
  EXPECT_GT(max_shift, 0.3);
}

}  // namespace
}  // namespace calica
