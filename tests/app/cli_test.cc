// The command line's bad-input contract, through the real binary: --threads
// beyond the one bound of core/threads.h is exit 2 with one stderr line
// naming the flag and the bound; a bad PNG is one line with no libpng text
// before it, and libpng's warnings appear only with --verbose (before or
// after the sub-command). Labelled `badinput` (ASan/UBSan tree too).
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "core/image_io.h"
#include "core/threads.h"
#include "calica_runner.h"

namespace calica {
namespace {

using Cli = CalicaRunner;

TEST(Threads, BoundIsFourTimesTheCoresAndAtLeastFour) {
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  EXPECT_EQ(MaxThreads(), std::max(4, 4 * cores));
  EXPECT_EQ(CheckThreadCount("--threads", 1), "");
  EXPECT_EQ(CheckThreadCount("--threads", MaxThreads()), "");
  EXPECT_EQ(CheckThreadCount("train.threads", 0, /*zero_means_default=*/true), "");
  for (long long bad : {0LL, -1LL, MaxThreads() + 1LL, 100000LL}) {
    const std::string why = CheckThreadCount("train.threads", bad);
    EXPECT_EQ(why.rfind("train.threads: ", 0), 0u) << why;
    EXPECT_NE(why.find(std::to_string(MaxThreads())), std::string::npos) << why;
  }
}

TEST_F(Cli, ThreadsBeyondTheBoundAreExitTwoNamingFlagAndBound) {
  const std::string bound = std::to_string(MaxThreads());
  const std::string big = std::to_string(MaxThreads() + 1);
  ExpectOneLineError("bench sim --threads 100000", {"--threads", "100000", bound});
  ExpectOneLineError("bench sim --threads " + big, {"--threads", big, bound});
  ExpectOneLineError("bench sim --threads -3", {"--threads"});
#if CALICA_TEST_HAVE_NET
  const std::string calibrate = "calibrate --model none --refine --data " + (dir_ / "seq") + " --out " + (dir_ / "r.json");
  ExpectOneLineError(calibrate + " --threads 100000", {"--threads", "100000", bound});
  ExpectOneLineError(calibrate + " --threads 0", {"--threads", bound});
  ExpectOneLineError("validate --threads 100000 --out " + (dir_ / "report"), {"--threads", "100000", bound});
  ExpectOneLineError("validate --threads " + big + " --out " + (dir_ / "report"), {"--threads", big, bound});
  EXPECT_FALSE(fs::exists(dir_ / "report"));
#endif
}

#if CALICA_TEST_HAVE_NET
// poses.txt sizes the refinement's covariance (effective frames), so a
// sequence's broken poses.txt is exit 2 naming the file and line, before any
// frame is read, and no RESULT.json is written.
TEST_F(Cli, BrokenPosesAreExitTwoNamingTheFile) {
  const std::string seq = dir_ / "posed";
  ASSERT_EQ(Calica("sim --scene city --frames 2 --seed 5 --drift none --quiet --out " + seq).rc, 0);
  const std::string poses = Slurp(fs::path(seq) / "poses.txt");
  std::ofstream(fs::path(seq) / "poses.txt") << poses.substr(0, poses.find('\n') + 1) << "1 0 0 0 0 1 0 x 0 0 1 0\n";
  ExpectOneLineError("calibrate --model none --refine --data " + seq + " --out " + (dir_ / "posed.json"),
                     {seq + "/poses.txt", "line 2", "'x' is not a finite number"});
  EXPECT_FALSE(fs::exists(dir_ / "posed.json"));
}
#endif

// A PNG whose IHDR is followed by an ancillary chunk with a wrong CRC:
// libpng warns ("tEXt: CRC error") and decodes the image.
std::string PngWithBadAncillaryCrc(const std::string& good) {
  const std::string chunk = std::string("\0\0\0\x04tEXtabcd\xde\xad\xbe\xef", 16);
  return good.substr(0, 33) + chunk + good.substr(33);
}

TEST_F(Cli, BadPngIsOneLineWithoutLibpngText) {
  WritePng(dir_ / "good.png", cv::Mat(40, 60, CV_8UC3, cv::Scalar(10, 20, 30)));
  const std::string good = Slurp(dir_ / "good.png");
  std::ofstream(dir_ / "truncated.png", std::ios::binary) << good.substr(0, good.size() / 2);
  std::string crc = good;
  crc[crc.find("IDAT") + 6] ^= 0x55;  // compressed data no longer matches its CRC
  std::ofstream(dir_ / "crc.png", std::ios::binary) << crc;
  std::string wide = good;  // IHDR width 2^20 (and a CRC that no longer fits)
  wide[16] = 0, wide[17] = 0x10, wide[18] = 0, wide[19] = 0;
  std::ofstream(dir_ / "wide.png", std::ios::binary) << wide;
  for (const char* name : {"truncated.png", "crc.png", "wide.png"})
    ExpectOneLineError("info " + (dir_ / name), {dir_ / name, "not a readable image (PNG: "});
}

TEST_F(Cli, PngWarningsOnlyWithVerbose) {
  WritePng(dir_ / "good.png", cv::Mat(40, 60, CV_8UC3, cv::Scalar(10, 20, 30)));
  std::ofstream(dir_ / "warn.png", std::ios::binary) << PngWithBadAncillaryCrc(Slurp(dir_ / "good.png"));
  const Result quiet = Calica("info " + (dir_ / "warn.png"));
  EXPECT_EQ(quiet.rc, 0) << quiet.err;
  EXPECT_EQ(quiet.err, "");
  for (const std::string& args : {"--verbose info " + (dir_ / "warn.png"), "info " + (dir_ / "warn.png") + " --verbose"}) {
    const Result verbose = Calica(args);
    EXPECT_EQ(verbose.rc, 0) << verbose.err;
    EXPECT_NE(verbose.err.find("libpng: " + (dir_ / "warn.png") + ": tEXt: CRC error"), std::string::npos) << verbose.err;
    EXPECT_EQ(verbose.out, quiet.out);
  }
}

// `checkerboard --score RESULT.json`: a run whose predicted theta is the
// truth scores the floor (eps_truth), a believed theta 20 px off scores
// more; a missing, invalid (a key twice too) or wrong-sized RESULT.json is
// exit 2 naming it, before the boards are detected, and no CALIB.json is
// written.
TEST_F(Cli, CheckerboardScoreReadsAResultAndRefusesBadOnes) {
  const std::string seq = dir_ / "boards";
  ASSERT_EQ(Calica("sim --scene checkerboard --frames 2 --seed 81 --drift none --quiet --out " + seq).rc, 0);
  const nlohmann::json truth = nlohmann::json::parse(Slurp(fs::path(seq) / "calib_usm.json"));
  nlohmann::json off = truth;
  off["f"] = truth["f"].get<double>() + 20;
  auto result = [&](const nlohmann::json& predicted, const nlohmann::json& believed) {
    return nlohmann::json{{"frames", {{{"frame", 0}, {"id", "a"}, {"believed", believed}, {"predicted", predicted}, {"truth", truth}},
                                      {{"frame", 1}, {"id", "b"}, {"believed", believed}, {"predicted", predicted}, {"truth", nullptr}}}}}
        .dump();
  };
  std::ofstream(dir_ / "good.json") << result(truth, off);
  const std::string calib = dir_ / "calib.json";
  const Result ok = Calica("checkerboard --data " + seq + " --score " + (dir_ / "good.json") + " --out " + calib);
  ASSERT_EQ(ok.rc, 0) << ok.err;
  const nlohmann::json scored = nlohmann::json::parse(Slurp(calib))["scored"];
  EXPECT_EQ(scored["frames"], 1) << "the frame without a truth is not scored";
  EXPECT_DOUBLE_EQ(scored["eps_pred_px"].get<double>(), scored["eps_truth_px"].get<double>());
  EXPECT_GT(scored["eps_believed_px"].get<double>(), scored["eps_pred_px"].get<double>() + 1.0);
  nlohmann::json small = truth;
  small["width"] = 640;
  std::ofstream(dir_ / "small.json") << result(small, truth);
  std::ofstream(dir_ / "text.json") << "frames: no";
  std::ofstream(dir_ / "twice.json") << "{\"frames\": [], \"frames\": []}";
  const std::string out = dir_ / "bad-calib.json";
  ExpectOneLineError("checkerboard --data " + seq + " --score " + (dir_ / "missing.json") + " --out " + out,
                     {dir_ / "missing.json"});
  ExpectOneLineError("checkerboard --data " + seq + " --score " + (dir_ / "text.json") + " --out " + out,
                     {dir_ / "text.json", "invalid JSON"});
  ExpectOneLineError("checkerboard --data " + seq + " --score " + (dir_ / "twice.json") + " --out " + out,
                     {dir_ / "twice.json", "frames"});
  ExpectOneLineError("checkerboard --data " + seq + " --score " + (dir_ / "small.json") + " --out " + out,
                     {dir_ / "small.json", "frame 0", "image size"});
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace calica
