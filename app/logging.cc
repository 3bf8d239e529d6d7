// Third-party diagnostics routed through calica's logger (core/log.h), so a
// successful run prints nothing on stderr and an error is calica's one line.
//
// glog carries Ceres' messages and, in Debian's libtorch (built with glog),
// c10's warnings too (e.g. "scatter_reduce() is in beta"): c10's default
// WarningHandler logs them with LOG(WARNING). That route covers every
// thread, which c10::Warning::set_warning_handler would not (its handler is
// thread-local in libtorch 1.13, so intra-op and worker threads kept the
// default). So the app initialises glog itself (no "Logging before
// InitGoogleLogging" line), writes no glog files and nothing to stderr below
// FATAL, and forwards each message to calica's logger through a LogSink.
#include <glog/logging.h>

#include <string>

#include "app/command.h"
#include "core/log.h"

namespace calica::app {
namespace {

LogLevel FromGlog(google::LogSeverity severity) {
  switch (severity) {
    case google::GLOG_INFO: return LogLevel::kInfo;
    case google::GLOG_WARNING: return LogLevel::kWarning;
    default: return LogLevel::kError;
  }
}

class GlogToCalica : public google::LogSink {
 public:
  void send(google::LogSeverity severity, const char* /*full_filename*/, const char* base_filename, int line,
            const google::LogMessageTime& /*time*/, const char* message, size_t message_len) override {
    Log(FromGlog(severity), std::string("glog ") + base_filename + ":" + std::to_string(line),
        std::string(message, message_len));
  }
};

}  // namespace

void InitThirdPartyLogging(const char* argv0) {
  static GlogToCalica sink;
  if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging(argv0);
  for (google::LogSeverity s = google::GLOG_INFO; s < google::NUM_SEVERITIES; ++s) google::SetLogDestination(s, "");
  FLAGS_logtostderr = false;
  FLAGS_alsologtostderr = false;
  FLAGS_stderrthreshold = google::GLOG_FATAL;  // a FATAL is a crash: its line stays on stderr
  google::AddLogSink(&sink);
  SetThirdPartyVerbose(false);
}

void SetThirdPartyVerbose(bool verbose) {
  SetVerbose(verbose);
  // Below minloglevel glog drops a message before any sink sees it.
  FLAGS_minloglevel = verbose ? google::GLOG_INFO : google::GLOG_ERROR;
}

}  // namespace calica::app
