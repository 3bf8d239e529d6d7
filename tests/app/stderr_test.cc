// Successful runs print nothing on stderr (DESIGN.md "Errors"): `calica
// sim` (tiny), `calica info` of the sequence, `calica calibrate` with the
// shipped model; --verbose shows plain progress lines and the libraries'
// messages (glog, c10) through calica's logger.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "calica_runner.h"

namespace calica {
namespace {

using CleanStderr = CalicaRunner;

TEST_F(CleanStderr, SuccessfulRunsPrintNothingOnStderr) {
  const std::string seq = dir_ / "seq";
  const Result sim = Calica("sim --scene city --frames 1 --out " + seq);
  ASSERT_EQ(sim.rc, 0) << sim.err;
  EXPECT_EQ(sim.err, "");
  const Result info = Calica("info " + seq);
  EXPECT_EQ(info.rc, 0) << info.err;
  EXPECT_EQ(info.err, "");
  // With --verbose, a plain progress line (stderr is not a terminal).
  const Result verbose_sim = Calica("--verbose sim --scene city --frames 1 --out " + seq);
  EXPECT_EQ(verbose_sim.rc, 0) << verbose_sim.err;
  EXPECT_NE(verbose_sim.err.find("calica sim city: 1/1 frames"), std::string::npos) << verbose_sim.err;
#if CALICA_TEST_HAVE_NET
  const std::string calibrate = "calibrate --model " CALICA_ASSETS_DIR "/models/calica-s.safetensors --data " + seq + " --out " + (dir_ / "r.json");
  const Result quiet = Calica(calibrate);
  EXPECT_EQ(quiet.rc, 0) << quiet.err;
  // The summary line ("calica calibrate: N frames ...") is the command's
  // output: on stdout. Nothing on stderr.
  EXPECT_EQ(quiet.err, "");
  EXPECT_EQ(quiet.out.rfind("calica calibrate: ", 0), 0u) << quiet.out;
  // The libraries' messages (glog before init, c10's beta warning) are there
  // with --verbose, through calica's logger.
  const Result verbose = Calica(calibrate + " --verbose");
  EXPECT_EQ(verbose.rc, 0) << verbose.err;
  EXPECT_EQ(verbose.err.find("Logging before InitGoogleLogging"), std::string::npos) << verbose.err;
  EXPECT_NE(verbose.err.find("calica: [warning] glog "), std::string::npos) << verbose.err;
#endif
}

}  // namespace
}  // namespace calica
