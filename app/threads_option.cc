#include "core/threads.h"

#include "app/command.h"

namespace calica::app {

CLI::Validator ThreadCount(bool zero_means_default) {
  return CLI::Validator(
      [zero_means_default](std::string& text) -> std::string {
        long long n = 0;
        if (!CLI::detail::lexical_cast(text, n)) return "'" + text + "' is not an integer";
        const std::string why = CheckThreadCount("--threads", n, zero_means_default);
        // CLI11 prefixes the option's name itself.
        return why.empty() ? why : why.substr(std::string("--threads: ").size());
      },
      "THREADS<=" + std::to_string(MaxThreads()));
}

}  // namespace calica::app
