// A gtest fixture for the tests that run the calica binary (CALICA_EXE)
// with stdout and stderr captured apart (stderr is a file, not a tty), in a
// scratch folder of the test.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../core/temp_dir.h"

namespace calica {

namespace fs = std::filesystem;  // NOLINT: test helper header

struct Result {
  int rc = -1;
  std::string out, err;
};

inline std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline int Lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

class CalicaRunner : public ::testing::Test {
 protected:
  CalicaRunner() : dir_("calica_cli_") {}

  // Runs `calica ARGS` with stdout and stderr in files (stderr not a tty).
  Result Calica(const std::string& args) const {
    const std::string out = dir_ / ".stdout", err = dir_ / ".stderr";
    const std::string cmd = std::string("'") + CALICA_EXE + "' " + args + " >'" + out + "' 2>'" + err + "'";
    const int status = std::system(cmd.c_str());
    Result r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

  // Exit 2 and exactly one stderr line containing every one of `parts`.
  void ExpectOneLineError(const std::string& args, const std::vector<std::string>& parts) const {
    const Result r = Calica(args);
    EXPECT_EQ(r.rc, 2) << args << "\n" << r.err;
    EXPECT_EQ(Lines(r.err), 1) << args << "\n" << r.err;
    EXPECT_EQ(r.err.find("libpng"), std::string::npos) << r.err;
    for (const std::string& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << args << ": no '" << p << "' in\n" << r.err;
  }

  testing_util::TempDir dir_;
};

}  // namespace calica
