// Scenario files: many scenarios in one HDF5 file (layout in docs/scenario-format.md).
//
//   write_scenarios("train.h5", scenarios);            // or ScenarioWriter for streaming
//   ScenarioFile file("train.h5");                     // validates the structure on open
//   Scenario s = file.read(17);                        // reads only scenario 17; thread-safe
//
// Every scenario read back has passed data::validate() and has its map index built.
#pragma once
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "data/scenario.h"

namespace tddm::data {

constexpr int64_t kScenarioSchemaVersion = 1;
inline constexpr const char* kScenarioFormat = "tddm.scenarios";

// Writes scenarios one at a time to a temporary file beside `path`; close() renames it into place.
// Destroyed without close() (an error, an exception), it removes the temporary: no half-written
// file ever appears under the final name.
class ScenarioWriter {
 public:
  // threads: compression threads (0 = one per core); the file's bytes do not depend on it.
  explicit ScenarioWriter(const std::string& path, int threads = 0);
  ~ScenarioWriter();
  ScenarioWriter(const ScenarioWriter&) = delete;
  ScenarioWriter& operator=(const ScenarioWriter&) = delete;
  // Validates s (data::validate) and appends it. Ids must be unique within the file.
  void add(const Scenario& s);
  void close();
  int64_t count() const;
  // The root attribute `world_version`: which generator made the scenarios ("1", ...; "recorded" for
  // converted logs). Not written when empty; readers then report "unversioned".
  void set_world_version(const std::string& version);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes all scenarios atomically (temp + rename).
void write_scenarios(const std::string& path, const std::vector<Scenario>& scenarios);

// A scenario file opened for random access. Opening checks the format attribute, the schema version,
// every dataset's presence, dtype and shape, and the per-scenario index; a problem throws one line
// naming the file and the key. read() may be called from several threads at once.
class ScenarioFile {
 public:
  explicit ScenarioFile(const std::string& path);
  ~ScenarioFile();
  ScenarioFile(const ScenarioFile&) = delete;
  ScenarioFile& operator=(const ScenarioFile&) = delete;

  const std::string& path() const { return path_; }
  // The file's world_version attribute, "unversioned" where it has none (files written before it).
  const std::string& world_version() const { return world_version_; }
  size_t size() const { return ids_.size(); }
  const std::vector<std::string>& ids() const { return ids_; }
  const std::vector<std::string>& types() const { return types_; }
  // Frames of each scenario, without reading it.
  int64_t num_frames(size_t index) const { return num_frames_.at(index); }
  // Index of a scenario id, or -1.
  int64_t index_of(const std::string& id) const;

  // Reads one scenario (and nothing else); throws naming the file, scenario and key on bad content.
  Scenario read(size_t index) const;
  Scenario read(const std::string& id) const;

 private:
  struct Tables;
  std::string path_, world_version_ = "unversioned";
  std::vector<std::string> ids_, types_, map_names_;
  std::vector<int64_t> num_frames_;
  std::unordered_map<std::string, int64_t> by_id_;
  std::unique_ptr<Tables> tables_;
  mutable std::mutex mu_;  // serializes this file's HDF5 calls
};

// Reads every scenario of a file.
std::vector<Scenario> read_scenarios(const std::string& path);

}  // namespace tddm::data
