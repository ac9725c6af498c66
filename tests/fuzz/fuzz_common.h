// What every fuzz harness checks: a reader given any bytes either succeeds or throws tddm::Error
// with a one-line message naming the file it read. Anything else (another exception type, a message
// over several lines or naming nothing, a crash or a sanitizer report) is a finding: abort() makes
// libFuzzer keep the input.
#pragma once
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <typeinfo>

#include "util/error.h"

namespace tddm::fuzz {

// A per-process scratch folder in memory where the system has one (/dev/shm), else the temp folder.
inline std::filesystem::path scratch_dir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? std::filesystem::path("/dev/shm")
                                                                           : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("tddm-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void write_bytes(const std::filesystem::path& path, const uint8_t* data, size_t size) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
}

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "tddm fuzz finding: %s\n", what.c_str());
  std::abort();
}

// Runs read(); a tddm::Error must be one line naming `must_name` (the file the reader was given).
template <class Read>
void expect_clean(Read&& read, std::string_view must_name) {
  static const bool verbose = std::getenv("TDDM_FUZZ_VERBOSE") != nullptr;  // replays: say what each input gave
  try {
    read();
    if (verbose) std::fprintf(stderr, "read cleanly\n");
  } catch (const Error& e) {
    const std::string_view msg = e.what();
    if (verbose) std::fprintf(stderr, "error: %s\n", e.what());
    if (msg.empty()) finding("empty error message");
    if (msg.find('\n') != std::string_view::npos) finding("error over several lines: " + std::string(msg));
    if (!must_name.empty() && msg.find(must_name) == std::string_view::npos)
      finding("error does not name '" + std::string(must_name) + "': " + std::string(msg));
  } catch (const std::exception& e) {
    finding(std::string("not a tddm::Error (") + typeid(e).name() + "): " + e.what());
  }
}

}  // namespace tddm::fuzz
