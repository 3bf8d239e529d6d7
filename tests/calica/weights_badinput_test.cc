// A truncated weight file given to the calica binary: one line on stderr and
// exit code 2 (DESIGN.md "Errors"), never a crash.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>

#include "calica/net/weights.h"
#include "core/atomic_file.h"
#include "tests/core/temp_dir.h"
#include "tests/run_command.h"

namespace calica::net {
namespace {
namespace fs = std::filesystem;

using testing_util::RunCommand;

TEST(WeightsBadInput, TruncatedModelExits2) {
  const std::string calica = std::string(CALICA_BINARY_DIR) + "/app/calica";
  ASSERT_TRUE(fs::exists(calica)) << calica;
  CalicaNet model(ParseNetConfig("model: {input_width: 64, input_height: 32}\n", "test"));
  const std::string bytes = EncodeSafeTensors(ModelToSafeTensors(model));
  const testing_util::TempDir tmp("calica_badinput_");
  const fs::path dir = tmp.path();
  const std::string good = (dir / "good.safetensors").string(), bad = (dir / "truncated.safetensors").string();
  WriteFileAtomically(good, bytes);
  for (size_t n : {size_t(3), bytes.size() / 3, bytes.size() - 7}) {
    WriteFileAtomically(bad, bytes.substr(0, n));
    const auto [code, out] = RunCommand(calica + " calibrate --model " + bad + " --data " + dir.string() + " --out " +
                                 (dir / "r.json").string());
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find("truncated.safetensors"), std::string::npos) << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "one line: " << out;
    EXPECT_FALSE(fs::exists(dir / "r.json"));
  }
  // Control: the intact file gets past the model check (and fails on the
  // data folder instead, which is not a dataset).
  const auto [code, out] = RunCommand(calica + " calibrate --model " + good + " --data " + dir.string() + " --out " +
                               (dir / "r.json").string());
  EXPECT_EQ(code, 2);
  EXPECT_EQ(out.find("good.safetensors"), std::string::npos) << out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace calica::net
