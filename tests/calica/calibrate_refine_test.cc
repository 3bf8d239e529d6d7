// `calica calibrate --refine` end to end on a rendered city sequence: the
// RESULT.json contract (DESIGN.md: stages, image-space errors) and, from the
// true theta, a solution that stays there; bad usage exits 2 with one line.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/core/temp_dir.h"
#include "tests/run_command.h"

namespace calica {
namespace {
namespace fs = std::filesystem;

using testing_util::RunCommand;

TEST(CalibrateRefine, WritesStagesAndImageSpaceErrorsAndStaysAtTheTruth) {
  const std::string calica = std::string(CALICA_BINARY_DIR) + "/app/calica";
  ASSERT_TRUE(fs::exists(calica)) << calica;
  const testing_util::TempDir tmp("calica_refine_cli_");
  const fs::path seq = tmp.path() / "seq", out = tmp.path() / "r.json";
  // No drift: the nominal theta (the believed one without --believed) is the truth.
  auto [code, text] = RunCommand(calica + " sim --scene city --frames 3 --seed 5 --quiet --out " + seq.string());
  ASSERT_EQ(code, 0) << text;
  std::tie(code, text) =
      RunCommand(calica + " calibrate --model none --refine --window 3 --data " + seq.string() + " --out " + out.string());
  ASSERT_EQ(code, 0) << text;
  nlohmann::json r;
  std::ifstream(out) >> r;
  ASSERT_EQ(r["frames"].size(), 3u);
  for (const auto& f : r["frames"]) {
    ASSERT_TRUE(f["stages"].contains("refined"));
    EXPECT_FALSE(f["stages"].contains("net"));
    EXPECT_EQ(f["predicted"], f["stages"]["refined"]);
    const std::string status = f["refine"]["status"];
    EXPECT_TRUE(status == "converged" || status == "partial") << status;
    // From the truth the solve stays within 0.15 deg and 3 px of it: on city
    // windows it measured 0.015-0.025 deg and 1.1-1.6 px field RMS (the
    // edges' sub-pixel noise), so these bounds leave ~5x margin and still
    // fail a solve that walks off (the failures seen are > 0.3 deg, > 20 px).
    EXPECT_LT(f["errors"]["rot_axis_mean_deg"].get<double>(), 0.15);
    EXPECT_LT(f["errors"]["field_rms_px"].get<double>(), 3.0);
    EXPECT_LT(f["errors"]["overlay_rms_px"].get<double>(), 3.0);
    EXPECT_LT(f["stage_errors"]["none"]["field_rms_px"].get<double>(), 1e-9);  // unproject-project round trip
  }
  EXPECT_TRUE(r["summary"]["stages"].contains("refined"));
  EXPECT_GT(r["summary"]["refine_ms_per_window"].get<double>(), 0.0);
  EXPECT_EQ(r["summary"]["refine_start"], "global");
  // The loop's local solve alone (--refine-start local) from the truth: the
  // same bounds.
  const fs::path out_local = tmp.path() / "local.json";
  std::tie(code, text) = RunCommand(calica + " calibrate --model none --refine --refine-start local --window 3 --data " +
                                    seq.string() + " --out " + out_local.string());
  ASSERT_EQ(code, 0) << text;
  nlohmann::json l;
  std::ifstream(out_local) >> l;
  EXPECT_EQ(l["summary"]["refine_start"], "local");
  for (const auto& f : l["frames"]) {
    EXPECT_LT(f["errors"]["rot_axis_mean_deg"].get<double>(), 0.15);
    EXPECT_LT(f["errors"]["field_rms_px"].get<double>(), 3.0);
  }
}

TEST(CalibrateRefine, ModelNoneWithoutRefineIsBadUsage) {
  const std::string calica = std::string(CALICA_BINARY_DIR) + "/app/calica";
  const testing_util::TempDir tmp("calica_refine_cli_");
  const auto [code, text] =
      RunCommand(calica + " calibrate --model none --data " + tmp.path().string() + " --out " + (tmp.path() / "r.json").string());
  EXPECT_EQ(code, 2) << text;
  EXPECT_NE(text.find("--refine"), std::string::npos) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_FALSE(fs::exists(tmp.path() / "r.json"));
  const auto [code2, text2] = RunCommand(calica + " calibrate --model none --refine --refine-start far --data " +
                                         tmp.path().string() + " --out " + (tmp.path() / "r.json").string());
  EXPECT_EQ(code2, 2) << text2;
  EXPECT_NE(text2.find("--refine-start"), std::string::npos) << text2;
  EXPECT_EQ(std::count(text2.begin(), text2.end(), '\n'), 1) << text2;
}

}  // namespace
}  // namespace calica
