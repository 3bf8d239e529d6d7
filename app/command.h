// The command table of the `calica` executable (in the manner of COLMAP's
// command list): each sub-command lives in its own cmd_*.cc and registers
// itself with AddCommands(); its run function parses nothing itself, checks
// its inputs, calls one library function and returns an exit code:
//   0 success / gate passed, 1 gate failed, 2 bad usage or input.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>

namespace calica::app {

// Set by the chosen sub-command's CLI11 callback, run by main().
using Runner = std::function<int()>;

// One registration function per sub-command (cmd_<name>.cc).
void RegisterSim(CLI::App& app, Runner& runner);
void RegisterTrain(CLI::App& app, Runner& runner);
void RegisterCalibrate(CLI::App& app, Runner& runner);
void RegisterValidate(CLI::App& app, Runner& runner);
void RegisterCheckerboard(CLI::App& app, Runner& runner);
void RegisterBench(CLI::App& app, Runner& runner);
void RegisterInfo(CLI::App& app, Runner& runner);
void RegisterConvert(CLI::App& app, Runner& runner);

// For sub-commands whose library does not exist in this build yet: they are
// listed (so the CLI contract of DESIGN.md is visible) and refuse to run with
// exit code 2 and a line saying which issue provides them.
void RegisterUnavailable(CLI::App& app, Runner& runner, const std::string& name, const std::string& summary,
                         const std::string& usage, const std::string& issue);

// Validator of a --threads option: an integer in [1, MaxThreads()]
// (core/threads.h), or 0 too with zero_means_default.
CLI::Validator ThreadCount(bool zero_means_default = false);

// Third-party diagnostics (glog: Ceres, libtorch's c10 warnings) through
// calica's logger (core/log.h); call once at the start of main. Off until
// SetThirdPartyVerbose(true) (the global --verbose flag).
void InitThirdPartyLogging(const char* argv0);
void SetThirdPartyVerbose(bool verbose);

}  // namespace calica::app
