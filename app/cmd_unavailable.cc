#include <cstdio>

#include "app/command.h"

namespace calica::app {

void RegisterUnavailable(CLI::App& app, Runner& runner, const std::string& name, const std::string& summary,
                         const std::string& usage, const std::string& issue) {
  CLI::App* sub = app.add_subcommand(name, summary + " [not in this build yet: " + issue + "]");
  sub->footer("Usage (DESIGN.md): " + usage);
  sub->allow_extras();  // the flags are fixed by DESIGN.md but not parsed until the command exists
  sub->callback([&runner, name, issue] {
    runner = [name, issue] {
      std::fprintf(stderr, "calica %s: not available in this build (%s)\n", name.c_str(), issue.c_str());
      return 2;
    };
  });
}

}  // namespace calica::app
