// Shared by the libFuzzer targets in fuzz/ (one per file parser).
//
// Contract of a target: it feeds the input to calica's parser the way the
// application does and swallows only the errors calica documents for bad
// input (InputError, ConfigError). Anything else, a crash, a sanitizer
// report, CALICA_CHECK, another exception type (std::terminate aborts) or a
// hang, is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"

namespace calica::fuzz {

// Writes the input to DIR/file_name and returns the path, DIR being
// /dev/shm/calica-fuzz-PID (one per process, removed at exit; $TMPDIR or /tmp
// when /dev/shm is missing). Each call overwrites the file.
std::string WriteInput(const uint8_t* data, size_t size, const std::string& file_name);

// The per-process folder WriteInput writes into (created on first use).
const std::string& InputDir();

// Runs f(); InputError and ConfigError (bad input, as documented) return
// false, everything else propagates.
template <typename F>
bool Expect(F&& f) {
  try {
    f();
    return true;
  } catch (const InputError&) {
  } catch (const ConfigError&) {
  }
  return false;
}

}  // namespace calica::fuzz
