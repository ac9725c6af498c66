#include "bench/reference.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "util/error.h"
#include "util/files.h"

extern char** environ;

namespace tddm::bench {

namespace {

// The child's exit status, or -1 when it could not start or was killed.
int spawn_and_wait(const std::vector<std::string>& argv) {
  std::vector<char*> cargv;
  for (const std::string& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, cargv[0], nullptr, nullptr, cargv.data(), environ) != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A new, empty file of the temporary directory that nobody else can have claimed (mkstemp).
std::string unique_temp_file(const std::string& stem) {
  std::string path = (std::filesystem::temp_directory_path() / (stem + "_XXXXXX")).string();
  const int fd = ::mkstemp(path.data());
  TDDM_CHECK(fd >= 0, path, ": cannot create a temporary file");
  ::close(fd);
  return path;
}

}  // namespace

std::vector<std::string> reference_argv(const std::string& script) {
  const char* dir = std::getenv("TDDM_REFERENCE_DIR");
  const std::filesystem::path path = std::filesystem::path(dir ? dir : "tests/reference") / script;
  TDDM_CHECK(std::filesystem::exists(path), path.string(),
             ": no such reference script (run from the repository root, or set TDDM_REFERENCE_DIR)");
  const char* py = std::getenv("TDDM_PYTHON");
  const std::string python = py ? py : std::filesystem::exists(".venv/bin/python") ? ".venv/bin/python" : "python3";
  return {python, path.string()};
}

json run_reference(const std::string& script, const std::vector<std::string>& args, const std::string& what,
                   const std::string& needs) {
  std::vector<std::string> argv = reference_argv(script);
  const std::string out = unique_temp_file("tddm_" + std::filesystem::path(script).stem().string());
  struct Remove {
    std::string path;
    ~Remove() { std::filesystem::remove(path); }
  } remove{out};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.insert(argv.end(), {"--out", out});
  std::string shown;
  for (const std::string& a : argv) shown += (shown.empty() ? "" : " ") + a;
  std::fprintf(stderr, "running the reference: %s\n", shown.c_str());
  TDDM_CHECK(spawn_and_wait(argv) == 0, what, ": the reference script ", script, " failed (is ", needs, ")");
  try {
    return json::parse(read_text(out));
  } catch (const json::exception& e) {
    fail(out, ": the reference script ", script, " wrote no valid JSON (", e.what(), ")");
  }
}

}  // namespace tddm::bench
