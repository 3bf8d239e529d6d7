#include "core/log.h"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <memory>

namespace calica {

namespace {

std::atomic<bool> g_verbose{false};

// A logger of its own (not spdlog's default one, which a library linked into
// the same process might reconfigure), writing unbuffered to stderr.
spdlog::logger& Logger() {
  static const std::shared_ptr<spdlog::logger> logger = [] {
    auto l = std::make_shared<spdlog::logger>("calica", std::make_shared<spdlog::sinks::stderr_sink_mt>());
    l->set_pattern("calica: [%l] %v");
    l->set_level(spdlog::level::off);
    l->flush_on(spdlog::level::trace);
    return l;
  }();
  return *logger;
}

spdlog::level::level_enum ToSpdlog(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return spdlog::level::debug;
    case LogLevel::kInfo: return spdlog::level::info;
    case LogLevel::kWarning: return spdlog::level::warn;
    case LogLevel::kError: return spdlog::level::err;
  }
  return spdlog::level::err;
}

}  // namespace

void SetVerbose(bool verbose) {
  g_verbose = verbose;
  Logger().set_level(verbose ? spdlog::level::trace : spdlog::level::off);
}

bool Verbose() { return g_verbose; }

void Log(LogLevel level, const std::string& source, const std::string& message) {
  if (!g_verbose) return;
  Logger().log(ToSpdlog(level), "{}: {}", source, message);
}

}  // namespace calica
