// SceneDatasetWriter and the per-sample checks.
#include <cmath>
#include <optional>

#include "data/chunk_pipeline.h"
#include "data/h5_table.h"
#include "data/scene_dataset.h"
#include "util/error.h"
#include "util/files.h"
#include "util/h5.h"
#include "util/threads.h"

namespace tddm::data {

void check_sample(const SceneSample& s, const std::string& where) {
  const std::string who = cat(where, ": sample of scenario '", s.scenario_id, "' frame ", s.frame_index);
  for (const SceneKey& k : scene_keys()) {
    const size_t n = elements(k);
    if (k.is_bool) {
      const auto& v = *s.bools(k.name);
      TDDM_CHECK(v.size() == n, who, ": key '", k.name, "' has ", v.size(), " values, expected ", n);
      for (uint8_t b : v) TDDM_CHECK(b <= 1, who, ": key '", k.name, "' has a flag other than 0/1");
    } else {
      const auto& v = *s.floats(k.name);
      TDDM_CHECK(v.size() == n, who, ": key '", k.name, "' has ", v.size(), " values, expected ", n);
      for (float x : v) TDDM_CHECK(std::isfinite(x), who, ": key '", k.name, "' has a non-finite value");
    }
  }
}

namespace {

// Checked before anything is created: a bad level would otherwise fail on the compression threads.
const std::string& checked_options(const std::string& path, const SceneWriteOptions& o) {
  TDDM_CHECK(o.chunk_samples >= 1 && o.chunk_samples <= 65536, path, ": chunk_samples must lie in [1, 65536], got ",
             o.chunk_samples);
  TDDM_CHECK(o.deflate >= 0 && o.deflate <= 9, path, ": deflate (the zlib level) must lie in [0, 9], got ", o.deflate);
  checked_threads(o.threads, path + ": threads");
  return path;
}

}  // namespace

struct SceneDatasetWriter::Impl {
  AtomicPath out;
  std::optional<h5::File> file;
  ChunkPipeline pipeline;  // before the tables: they hand it chunks until they close
  std::vector<h5t::AppendTable> tables;
  std::vector<std::string> ids, types;
  std::vector<int64_t> frames;
  SceneWriteOptions opt;
  bool closed = false;

  Impl(const std::string& path, const SceneWriteOptions& o)
      : out(checked_options(path, o)), file(h5::File::create(out.temp())), pipeline(o.threads, o.deflate), opt(o) {
    const h5t::TableOptions topt{hsize_t(opt.chunk_samples), opt.deflate, &pipeline};
    for (const SceneKey& k : scene_keys()) {
      const h5::Dims shape(k.shape.begin(), k.shape.end());
      tables.push_back(k.is_bool ? h5t::AppendTable::create<uint8_t>(file->root(), k.name, shape, topt)
                                 : h5t::AppendTable::create<float>(file->root(), k.name, shape, topt));
    }
  }
};

SceneDatasetWriter::SceneDatasetWriter(const std::string& path, const SceneWriteOptions& opt)
    : impl_(std::make_unique<Impl>(path, opt)) {}
SceneDatasetWriter::~SceneDatasetWriter() = default;

int64_t SceneDatasetWriter::count() const { return int64_t(impl_->frames.size()); }

void SceneDatasetWriter::add(const SceneSample& s) {
  Impl& w = *impl_;
  TDDM_CHECK(!w.closed, w.out.final_path(), ": writer already closed");
  check_sample(s, w.out.final_path());
  const auto& keys = scene_keys();
  for (size_t k = 0; k < keys.size(); ++k) {
    if (keys[k].is_bool) w.tables[k].append(s.bools(keys[k].name)->data(), 1);
    else w.tables[k].append(s.floats(keys[k].name)->data(), 1);
  }
  w.ids.push_back(s.scenario_id);
  w.types.push_back(s.scenario_type);
  w.frames.push_back(s.frame_index);
}

void SceneDatasetWriter::close() {
  Impl& w = *impl_;
  if (w.closed) return;
  for (auto& t : w.tables) t.close();
  const h5::Location root = w.file->root();
  const hsize_t n = w.frames.size();
  h5::write_strings(root, "scenario_id", w.ids);
  h5::write_strings(root, "scenario_type", w.types);
  // Chunked (when non-empty) like the keys, so a reader can tell an empty file from a broken one.
  h5::write(root, "frame_index", w.frames, {n}, h5::WriteOptions{4096, 1, true});
  h5::set_attr(root, "format", std::string(kSceneFormat));
  h5::set_attr(root, "schema_version", kSceneSchemaVersion);
  h5::set_attr(root, "num_samples", int64_t(n));
  w.tables.clear();
  w.file.reset();
  w.out.commit();
  w.closed = true;
}

}  // namespace tddm::data
