// The message of the tddm::Error that f throws, or "" when it throws none: what a test of bad input
// asserts on (the one-line message names the file, key or tensor).
#pragma once
#include <functional>
#include <string>

#include "util/error.h"

namespace tddm::test {

inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace tddm::test
