#include "util/files.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "util/error.h"

namespace tddm {

AtomicPath::AtomicPath(std::string final_path) : final_(std::move(final_path)) {
  temp_ = cat(final_, ".tmp.", ::getpid());
}

AtomicPath::~AtomicPath() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
}

void AtomicPath::commit() {
  std::error_code ec;
  std::filesystem::rename(temp_, final_, ec);
  if (ec) fail(final_, ": cannot move temporary into place: ", ec.message());
  committed_ = true;
}

void write_text_atomic(const std::string& path, const std::string& text) {
  AtomicPath out(path);
  {
    std::ofstream f(out.temp(), std::ios::binary);
    if (!f) fail(path, ": cannot write");
    f << text;
    if (!f) fail(path, ": write failed");
  }
  out.commit();
}

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void make_dirs(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) fail(path, ": cannot create directory: ", ec.message());
}

bool file_exists(const std::string& path) { return std::filesystem::exists(path); }

std::string safe_file_name(const std::string& name) {
  std::string out;
  for (char c : name.substr(0, 100)) {
    const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '_';
    out += keep ? c : '_';
  }
  if (out.empty() || out[0] == '.') out.insert(out.begin(), '_');
  return out;
}

}  // namespace tddm
