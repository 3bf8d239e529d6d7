// calica's logger: diagnostics that are not the result of a command and not
// its one-line error (DESIGN.md "Errors"): third-party libraries' messages
// (libpng, glog from Ceres and libtorch, c10 warnings) and plain progress
// lines. Off by default, so a successful run prints nothing on stderr;
// SetVerbose(true) (`calica --verbose`) prints every level on stderr as
// "calica: [LEVEL] SOURCE: MESSAGE". Thread-safe.
#pragma once

#include <string>

namespace calica {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

// Off (the default): nothing is printed. On: every level is printed.
void SetVerbose(bool verbose);
bool Verbose();

// `source` names the origin, e.g. "libpng", "glog", "c10", "calica sim".
void Log(LogLevel level, const std::string& source, const std::string& message);

}  // namespace calica
