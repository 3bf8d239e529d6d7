// A CalicaRunner that also measures a run: the bad-input contract of
// DESIGN.md "Limits at the boundary" checked through the binary. Exit 2, one
// stderr line naming the file (or flag) and the key, within 2 s of CPU time
// and 500 MB of resident memory (the process's own, from wait4). CPU time,
// not wall time: ctest runs other tests beside these on a shared machine;
// wall time is only bounded loosely (10 s) against a hang.
#pragma once

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

#include "tests/app/calica_runner.h"

namespace calica {

struct Measured {
  int rc = -1;
  std::string err;
  double seconds = 0, cpu_seconds = 0;
  double peak_mb = 0;
};

class BoundedRunner : public CalicaRunner {
 protected:
  // Runs `calica ARGS...` (no shell) with stdout to /dev/null and stderr to
  // a file; its own peak RSS from wait4.
  Measured Run(const std::vector<std::string>& args) const {
    const std::string err = dir_ / ".stderr";
    std::vector<std::string> argv_s = {CALICA_EXE};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
      if (!freopen("/dev/null", "w", stdout) || !freopen(err.c_str(), "w", stderr)) _exit(126);
      execv(argv[0], argv.data());
      _exit(127);
    }
    Measured m;
    int status = 0;
    struct rusage usage {};
    wait4(pid, &status, 0, &usage);
    m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    m.cpu_seconds = usage.ru_utime.tv_sec + usage.ru_stime.tv_sec + 1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
    m.peak_mb = usage.ru_maxrss / 1024.0;  // ru_maxrss is in KiB on Linux
    m.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    m.err = Slurp(err);
    return m;
  }

  void ExpectBounded(const std::vector<std::string>& args, const std::vector<std::string>& parts) const {
    std::string shown;
    for (const auto& a : args) shown += a + " ";
    const Measured m = Run(args);
    EXPECT_EQ(m.rc, 2) << shown << "\n" << m.err;
    EXPECT_EQ(Lines(m.err), 1) << shown << "\n" << m.err;
    for (const std::string& p : parts) EXPECT_NE(m.err.find(p), std::string::npos) << shown << ": no '" << p << "' in\n" << m.err;
    EXPECT_LT(m.cpu_seconds, 2.0) << shown;
    EXPECT_LT(m.seconds, 10.0) << shown;
    EXPECT_LT(m.peak_mb, 500.0) << shown;
  }
};

}  // namespace calica
