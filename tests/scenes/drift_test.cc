// Drift profiles: bounded by their limits, deterministic, and each profile
// has its defining shape (shock steps at its frame, ramp is linear, ...).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/units.h"
#include "scenes/description.h"
#include "scenes/drift.h"

namespace calica {
namespace {

constexpr double kDeg = kRadPerDeg;
const Calibration kTheta0 = DefaultSceneDescription(SceneKind::kCity).rig.theta0;

double MaxAbsRotDeg(const DriftDeviation& d) { return d.rot.cwiseAbs().maxCoeff() / kDeg; }

// Every kind's name, and their sum ("random-walk+thermal+shock+ramp").
std::vector<std::string> EveryProfileAndTheirSum() {
  std::vector<std::string> names;
  std::string sum;
  for (DriftKind kind : AllDriftKinds()) {
    names.push_back(DriftKindName(kind));
    sum += (sum.empty() ? "" : "+") + names.back();
  }
  names.push_back(sum);
  return names;
}

std::string SumOfAllKinds() { return EveryProfileAndTheirSum().back(); }

std::string What(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Drift, EveryKindHasItsNameAndItsDefaults) {
  ASSERT_FALSE(AllDriftKinds().empty());
  std::set<std::string> names;
  for (DriftKind kind : AllDriftKinds()) {
    const std::string name = DriftKindName(kind);
    SCOPED_TRACE(name);
    EXPECT_TRUE(names.insert(name).second) << "two kinds named " << name;
    // The bare name and a file's `profile:` read back to the kind, with its defaults.
    const DriftSpec bare = LoadDriftSpec(name);
    ASSERT_EQ(bare.components.size(), 1u);
    EXPECT_EQ(bare.components[0].kind, kind);
    const DriftComponent d = DefaultDriftComponent(kind);
    EXPECT_EQ(bare.components[0].magnitude.f_px, d.magnitude.f_px);
    EXPECT_EQ(bare.components[0].magnitude.rot_deg, d.magnitude.rot_deg);
    const DriftSpec file = ParseDriftSpec("components:\n  - {profile: " + name + "}\n", "k.yaml");
    ASSERT_EQ(file.components.size(), 1u);
    EXPECT_EQ(file.components[0].kind, kind);
    EXPECT_EQ(DriftSpecYaml(file), DriftSpecYaml(bare));
    // Its defaults move theta within 60 frames (a kind that does nothing is a bug).
    const auto devs = EvaluateDrift(bare, kTheta0, 60, 0.1, 11);
    const auto again = EvaluateDrift(bare, kTheta0, 60, 0.1, 11);  // same seed: the same theta(t)
    for (size_t i = 0; i < devs.size(); ++i) {
      ASSERT_EQ(devs[i].df, again[i].df);
      ASSERT_TRUE(devs[i].rot == again[i].rot && devs[i].trans == again[i].trans);
    }
    double moved = 0.0;
    for (const DriftDeviation& dev : devs) moved = std::max({moved, std::abs(dev.df), dev.rot.norm()});
    EXPECT_GT(moved, 0.0);
    // Both name lists of the error messages offer it.
    EXPECT_NE(What([] { LoadDriftSpec("earthquake"); }).find(name), std::string::npos);
    EXPECT_NE(What([] { ParseDriftSpec("components:\n  - {profile: earthquake}\n", "e.yaml"); }).find(name),
              std::string::npos);
  }
}

TEST(Drift, EveryKindRoundTripsItsOwnKeys) {
  // The resolved YAML of each kind (magnitudes and the kind's own keys) reads
  // back to the same text, and an edited magnitude survives the trip.
  for (DriftKind kind : AllDriftKinds()) {
    SCOPED_TRACE(DriftKindName(kind));
    DriftSpec spec;
    spec.components.push_back(DefaultDriftComponent(kind));
    spec.components[0].magnitude.f_px = 12.5;
    const std::string yaml = DriftSpecYaml(spec);
    const DriftSpec back = ParseDriftSpec(yaml, "r.yaml");
    ASSERT_EQ(back.components.size(), 1u);
    EXPECT_EQ(back.components[0].kind, kind);
    EXPECT_EQ(back.components[0].magnitude.f_px, 12.5);
    EXPECT_EQ(DriftSpecYaml(back), yaml);
  }
}

TEST(Drift, NoneIsTheNominal) {
  const auto thetas = DriftedCalibrations(LoadDriftSpec("none"), kTheta0, 20, 0.1, 1);
  ASSERT_EQ(thetas.size(), 20u);
  for (const Calibration& t : thetas) {
    EXPECT_EQ(t.f, kTheta0.f);
    EXPECT_EQ(t.xi, kTheta0.xi);
    EXPECT_TRUE(t.cam_from_lidar.translation == kTheta0.cam_from_lidar.translation);
  }
}

TEST(Drift, EveryProfileStaysWithinItsLimitsOverALongRun) {
  // Tight limits so that the random walk certainly reaches them in 3000
  // frames (its rates give ~4 px/sqrt(s): ~70 px of spread in 300 s).
  for (const std::string& name : EveryProfileAndTheirSum()) {
    DriftSpec spec = LoadDriftSpec(name);
    spec.limits = {10.0, 0.02, 0.3, 0.01};
    const auto devs = EvaluateDrift(spec, kTheta0, 3000, 0.1, 7);
    for (const DriftDeviation& d : devs) {
      ASSERT_LE(std::abs(d.df), 10.0) << name;
      ASSERT_LE(std::abs(d.dxi), 0.02) << name;
      ASSERT_LE(MaxAbsRotDeg(d), 0.3 + 1e-12) << name;
      ASSERT_LE(d.trans.cwiseAbs().maxCoeff(), 0.01 + 1e-15) << name;
    }
  }
}

TEST(Drift, DefaultsLieWithinThePaperRanges) {
  const auto devs = EvaluateDrift(LoadDriftSpec(SumOfAllKinds()), kTheta0, 600, 0.1, 3);
  for (const DriftDeviation& d : devs) {
    ASSERT_LE(std::abs(d.df), 100.0);
    ASSERT_LE(std::abs(d.dxi), 0.48);
    ASSERT_LE(MaxAbsRotDeg(d), 2.0 + 1e-12);
    ASSERT_LE(d.trans.cwiseAbs().maxCoeff(), 0.2 + 1e-15);
    ASSERT_GE(kTheta0.xi + d.dxi, 0.0);
  }
}

TEST(Drift, DeterministicInSeedAndIndependentOfLength) {
  // Kinds whose defaults do not depend on the length (shock: frames / 2,
  // ramp: the last frame do).
  const DriftSpec spec = LoadDriftSpec("random-walk+thermal");
  const auto a = EvaluateDrift(spec, kTheta0, 200, 0.1, 42);
  const auto b = EvaluateDrift(spec, kTheta0, 200, 0.1, 42);
  const auto shorter = EvaluateDrift(spec, kTheta0, 50, 0.1, 42);
  const auto other = EvaluateDrift(spec, kTheta0, 200, 0.1, 43);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].df, b[i].df);
    ASSERT_TRUE(a[i].rot == b[i].rot);
    if (i < shorter.size()) {
      ASSERT_EQ(a[i].df, shorter[i].df);
    }
  }
  EXPECT_NE(a[100].df, other[100].df);
}

TEST(Drift, ShockStepsExactlyAtItsFrame) {
  const DriftSpec spec = ParseDriftSpec(
      "components:\n  - {profile: shock, frame: 17, f_px: 30, xi: 0.05, rot_deg: 1.5, trans_m: 0.1}\n", "s.yaml");
  const auto devs = EvaluateDrift(spec, kTheta0, 40, 0.1, 5);
  for (int i = 0; i < 40; ++i) {
    if (i < 17) {
      ASSERT_EQ(devs[i].df, 0.0) << i;
      ASSERT_EQ(devs[i].rot.norm(), 0.0) << i;
    } else {
      ASSERT_NEAR(std::abs(devs[i].df), 30.0, 1e-12) << i;
      ASSERT_NEAR(std::abs(devs[i].dxi), 0.05, 1e-12) << i;
      ASSERT_NEAR(devs[i].rot.norm(), 1.5 * kDeg, 1e-12) << i;  // about a seeded axis
      ASSERT_NEAR(devs[i].trans.norm(), 0.1, 1e-12) << i;
      ASSERT_TRUE(devs[i].rot == devs[17].rot);
    }
  }
  // The true theta of the frame carries exactly that deviation.
  const auto thetas = DriftedCalibrations(spec, kTheta0, 40, 0.1, 5);
  const Correction c = CorrectionBetween(kTheta0, thetas[20]);
  EXPECT_NEAR(c.df, devs[20].df, 1e-9);
  EXPECT_NEAR(RotationAngle(c.delta.rotation), 1.5 * kDeg, 1e-9);
}

TEST(Drift, DefaultShockIsAtHalfTheSequence) {
  const auto devs = EvaluateDrift(LoadDriftSpec("shock"), kTheta0, 30, 0.1, 5);
  EXPECT_EQ(devs[14].rot.norm(), 0.0);
  EXPECT_GT(devs[15].rot.norm(), 0.0);
}

TEST(Drift, RampIsLinearThenConstant) {
  const DriftSpec spec = ParseDriftSpec(
      "components:\n  - {profile: ramp, start_frame: 10, end_frame: 20, f_px: 50, rot_deg: 1.0}\n", "r.yaml");
  const auto devs = EvaluateDrift(spec, kTheta0, 30, 0.1, 9);
  EXPECT_EQ(devs[10].df, 0.0);
  EXPECT_NEAR(std::abs(devs[15].df), 25.0, 1e-9);
  EXPECT_NEAR(std::abs(devs[20].df), 50.0, 1e-9);
  EXPECT_EQ(devs[29].df, devs[20].df);
  EXPECT_NEAR(devs[15].rot.norm(), 0.5 * kDeg, 1e-12);
}

TEST(Drift, ThermalIsMostlyFocalLengthAndStartsAtZero) {
  const auto devs = EvaluateDrift(LoadDriftSpec("thermal"), kTheta0, 600, 0.1, 2);  // one 60 s period
  EXPECT_EQ(devs[0].df, 0.0);
  double max_f = 0, max_rot = 0;
  for (const DriftDeviation& d : devs) max_f = std::max(max_f, std::abs(d.df)), max_rot = std::max(max_rot, d.rot.norm());
  // Peak-to-peak amplitude 25 px (so |df| up to 25 px from the zero start)
  // and 0.15 deg: f dominates.
  EXPECT_GT(max_f, 10.0);
  EXPECT_LE(max_f, 25.0 + 1e-9);
  EXPECT_LE(max_rot, 0.15 * kDeg + 1e-12);
}

TEST(Drift, SumsAddComponents) {
  // A 10 px shock at frame 2 plus a 20 px ramp over frames 0..4 (each with a
  // seeded sign): before the shock only the ramp acts (5 px at frame 1);
  // after the ramp ends the total is 10 + 20 or |10 - 20|.
  const DriftSpec sum = ParseDriftSpec(
      "components:\n  - {profile: shock, frame: 2, f_px: 10}\n  - {profile: ramp, end_frame: 4, f_px: 20}\n", "s.yaml");
  const auto d = EvaluateDrift(sum, kTheta0, 6, 0.1, 1);
  EXPECT_NEAR(std::abs(d[1].df), 5.0, 1e-12);
  const double total = std::abs(d[5].df);
  EXPECT_TRUE(std::abs(total - 30.0) < 1e-12 || std::abs(total - 10.0) < 1e-12) << total;
  EXPECT_NEAR(std::abs((d[3].df - d[2].df) - (d[4].df - d[3].df)), 0.0, 1e-12);  // ramp slope constant
}

// A frame's deviation is the theta tangent (core/theta_tangent.h) at theta0:
// the true theta gives it back through ThetaTangent::Between, and its
// rotation is Eigen's angle-axis rotation of angle |rot| about rot / |rot|.
// 1e-12: a few ulps of the quaternion <-> rotation vector round trip at these
// sub-degree to few-degree angles; df 1e-9 px: f* - f0 at f ~ 700 px keeps
// ~1e-13 px of df.
TEST(Drift, DeviationIsTheThetaTangentAtTheta0) {
  const DriftSpec spec = LoadDriftSpec("random-walk+thermal+shock");
  const auto devs = EvaluateDrift(spec, kTheta0, 40, 0.1, 3);
  const auto thetas = DriftedCalibrations(spec, kTheta0, 40, 0.1, 3);
  double largest = 0;
  for (size_t i = 0; i < devs.size(); ++i) {
    const ThetaTangent back = ThetaTangent::Between(kTheta0, thetas[i]);
    EXPECT_NEAR(back.df, devs[i].df, 1e-9);
    EXPECT_NEAR(back.dxi, devs[i].dxi, 1e-12);
    EXPECT_LT((back.rot - devs[i].rot).norm(), 1e-12);
    EXPECT_LT((back.trans - devs[i].trans).norm(), 1e-12);
    EXPECT_TRUE(ThetaTangent::FromVector(devs[i].ToVector()).ToVector() == devs[i].ToVector());  // a relabelling
    const double angle = devs[i].rot.norm();
    largest = std::max(largest, angle);
    if (angle == 0) continue;
    const Eigen::Quaterniond eigen(Eigen::AngleAxisd(angle, devs[i].rot / angle));
    EXPECT_LT(eigen.angularDistance(devs[i].ToCorrection().delta.rotation), 1e-12);
  }
  EXPECT_GT(largest, 0.5 * kDeg);  // the shock turned the rig: the rotation part was exercised
}

TEST(Drift, NamesAndFileErrors) {
  EXPECT_EQ(LoadDriftSpec("thermal+shock").components.size(), 2u);
  EXPECT_THROW(LoadDriftSpec("earthquake"), ConfigError);
  try {
    ParseDriftSpec("limits: {f_px: 50}\ncomponents:\n  - {profile: shock, frame: 3, wobble: 2}\n", "d.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("d.yaml:3:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("components[0].wobble"), std::string::npos) << e.what();
  }
  try {
    ParseDriftSpec("components:\n  - {profile: shock, rot_deg: 5}\n", "d.yaml");  // beyond the paper's 2 deg
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("components[0].rot_deg"), std::string::npos) << e.what();
  }
  // The resolved form reads back to the same spec.
  const DriftSpec spec = LoadDriftSpec("thermal+shock");
  EXPECT_EQ(DriftSpecYaml(ParseDriftSpec(DriftSpecYaml(spec), "r")), DriftSpecYaml(spec));
}

}  // namespace
}  // namespace calica
