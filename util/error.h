// Errors with one-line messages that name the file, key, op or tensor at fault.
#pragma once
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace tddm {

// Concatenates its arguments with operator<< (a small stand-in for std::format, absent in GCC 12).
template <class... Args>
std::string cat(Args&&... args) {
  std::ostringstream out;
  (out << ... << std::forward<Args>(args));
  return out.str();
}

// Control characters as escapes (\n, \x01): names quoted from a corrupt file may hold any byte, and
// an error stays one line whatever it quotes (found by fuzz_checkpoint: a parameter name with '\n').
inline std::string one_line(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u != 0x7f) {
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      const char* hex = "0123456789abcdef";
      out += "\\x", out += hex[u >> 4], out += hex[u & 15];
    }
  }
  return out;
}

// Every error the framework raises on bad input. The CLI prints what() on one line and exits 1.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(one_line(what)) {}
};

template <class... Args>
[[noreturn]] void fail(Args&&... args) {
  throw Error(cat(std::forward<Args>(args)...));
}

#define TDDM_CHECK(cond, ...)                 \
  do {                                        \
    if (!(cond)) ::tddm::fail(__VA_ARGS__);   \
  } while (0)

}  // namespace tddm
