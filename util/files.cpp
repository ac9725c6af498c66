#include "util/files.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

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
  remove_stale_temporaries(final_);
}

void remove_stale_temporaries(const std::string& final_path) {
  namespace fs = std::filesystem;
  const fs::path final_p(final_path);
  const fs::path dir = final_p.parent_path().empty() ? fs::path(".") : final_p.parent_path();
  const std::string name = final_p.filename().string();
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string f = e.path().filename().string();
    for (const char* mark : {".tmp.", ".old."}) {
      const std::string prefix = name + mark;
      if (f.size() <= prefix.size() || f.compare(0, prefix.size(), prefix) != 0) continue;
      const std::string pid = f.substr(prefix.size());
      if (pid.find_first_not_of("0123456789") != std::string::npos || pid.size() > 9) continue;
      const pid_t p = pid_t(std::stol(pid));
      if (p == ::getpid() || ::kill(p, 0) == 0 || errno != ESRCH) continue;  // its writer may still run
      std::error_code rm;
      fs::remove_all(e.path(), rm);
    }
  }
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
