// Files are written to a temporary name beside the target and renamed into place, so a crash or an
// error never leaves a half-written file under the final name.
#pragma once
#include <string>

namespace tddm {

class AtomicPath {
 public:
  explicit AtomicPath(std::string final_path);
  AtomicPath(const AtomicPath&) = delete;
  AtomicPath& operator=(const AtomicPath&) = delete;
  ~AtomicPath();  // removes the temporary if commit() was not reached
  // Where to write now.
  const std::string& temp() const { return temp_; }
  const std::string& final_path() const { return final_; }
  // Renames the temporary onto the final name (atomic on one filesystem), then removes the
  // temporaries of this name that killed processes left (remove_stale_temporaries).
  void commit();

 private:
  std::string final_;
  std::string temp_;
  bool committed_ = false;
};

// Removes `<final_path>.tmp.<pid>` and `<final_path>.old.<pid>` (files or folders) whose process is
// gone: what a writer killed with SIGKILL left behind. A live process's temporaries stay.
void remove_stale_temporaries(const std::string& final_path);

void write_text_atomic(const std::string& path, const std::string& text);
std::string read_text(const std::string& path);
// Creates a directory (and parents); throws naming it on failure.
void make_dirs(const std::string& path);
bool file_exists(const std::string& path);
// A name from data (a scenario id) made safe to join into a path: letters, digits, '.', '-' and '_'
// kept, every other byte '_' (no '/', so it cannot leave the folder it is joined to), at most 100
// bytes, never empty, never starting with '.' (so never "." or "..").
std::string safe_file_name(const std::string& name);

}  // namespace tddm
