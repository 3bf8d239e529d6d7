// The error tiers of DESIGN.md:
//  - bugs: CALICA_CHECK (abort with a message);
//  - bad configuration: ConfigError naming the option / file:line:key;
//  - bad input files: InputError carrying the path, a location (line or byte
//    offset, may be empty) and the reason.
// The app turns ConfigError and InputError into one line on stderr and exit 2.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace calica {

class InputError : public std::runtime_error {
 public:
  InputError(std::string path, std::string location, const std::string& reason)
      : std::runtime_error(Format(path, location, reason)), path_(std::move(path)), location_(std::move(location)) {}
  const std::string& path() const { return path_; }
  const std::string& location() const { return location_; }

 private:
  // The app promises one line per error; library messages (OpenEXR, PCL)
  // may span several, so line breaks in the reason become spaces.
  static std::string Format(const std::string& path, const std::string& location, std::string reason) {
    for (char& c : reason)
      if (c == '\n' || c == '\r') c = ' ';
    return path + (location.empty() ? "" : ":" + location) + ": " + reason;
  }
  std::string path_, location_;
};

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace calica

#define CALICA_CHECK(cond)                                                              \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);     \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)
