// The message of the calica::InputError that f() throws, or "(no InputError)"
// when it throws none (any other exception propagates and fails the test).
#pragma once

#include <functional>
#include <string>

#include "core/error.h"

namespace calica::testing_util {

inline std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

}  // namespace calica::testing_util
