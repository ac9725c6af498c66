#include "bench/reference.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "util/error.h"
#include "util/files.h"

namespace tddm::bench {

std::string reference_command(const std::string& script) {
  const char* dir = std::getenv("TDDM_REFERENCE_DIR");
  const std::filesystem::path path = std::filesystem::path(dir ? dir : "tests/reference") / script;
  TDDM_CHECK(std::filesystem::exists(path), path.string(),
             ": no such reference script (run from the repository root, or set TDDM_REFERENCE_DIR)");
  const char* py = std::getenv("TDDM_PYTHON");
  const std::string python = py ? py : std::filesystem::exists(".venv/bin/python") ? ".venv/bin/python" : "python3";
  return python + " " + path.string();
}

json run_reference(const std::string& script, const std::string& args, const std::string& what) {
  const std::string out = (std::filesystem::temp_directory_path() / cat("tddm_", script, "_", ::getpid(), ".json")).string();
  const std::string cmd = cat(reference_command(script), " ", args, " --out ", out);
  std::fprintf(stderr, "running the PyTorch reference: %s\n", cmd.c_str());
  TDDM_CHECK(std::system(cmd.c_str()) == 0, what, ": the PyTorch reference failed (is torch installed? tools/setup.sh --torch)");
  json j = json::parse(read_text(out));
  std::filesystem::remove(out);
  return j;
}

}  // namespace tddm::bench
