// SceneDataset: opening (validation of every key), chunk decoding in both modes, single samples.
#include "data/scene_dataset.h"

#include <hdf5.h>

#include <chrono>
#include <cmath>
#include <cstring>

#include "data/h5_table.h"
#include "util/error.h"
#include "util/h5.h"
#include "util/h5_chunks.h"

namespace tddm::data {

namespace {

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}


h5::Dims row_shape(const SceneKey& k) { return h5::Dims(k.shape.begin(), k.shape.end()); }

}  // namespace

// One open dataset per key, with what the raw decoder needs to know about its storage.
struct SceneDataset::Keys {
  h5::File file;
  std::vector<h5t::Table> tables;
  std::vector<size_t> elem_size, row_elems;
};

const float* SceneChunk::floats(size_t k, int64_t i) const {
  return reinterpret_cast<const float*>(keys[k].data()) + size_t(i - first) * elements(scene_keys()[k]);
}

const uint8_t* SceneChunk::bools(size_t k, int64_t i) const {
  return keys[k].data() + size_t(i - first) * elements(scene_keys()[k]);
}

size_t SceneChunk::bytes() const {
  size_t n = 0;
  for (auto& k : keys) n += k.size();
  return n;
}

SceneDataset::SceneDataset(const std::string& path) : path_(path) {
  h5::File file = h5::File::open_read(path);
  const h5::Location root = file.root();
  TDDM_CHECK(h5::has_attr(root, "format") && h5::attr_string(root, "format") == kSceneFormat, path,
             ": not a scene-tensor dataset (attribute 'format' is not '", kSceneFormat, "')");
  TDDM_CHECK(h5::has_attr(root, "schema_version"), path, ": attribute 'schema_version' missing");
  const int64_t version = h5::attr_int(root, "schema_version");
  TDDM_CHECK(version == kSceneSchemaVersion, path, ": schema_version ", version, ", this build reads ",
             kSceneSchemaVersion);
  const h5t::Table frames = h5t::Table::open<int64_t>(root, "frame_index", {});
  frame_index_ = frames.read<int64_t>(0, frames.rows());
  const hsize_t n = frame_index_.size();
  scenario_id_ = h5::read_strings(root, "scenario_id");
  scenario_type_ = h5::read_strings(root, "scenario_type");
  TDDM_CHECK(scenario_id_.size() == n, path, ": 'scenario_id' has ", scenario_id_.size(), " rows, expected ", n);
  TDDM_CHECK(scenario_type_.size() == n, path, ": 'scenario_type' has ", scenario_type_.size(), " rows, expected ", n);
  auto keys = std::make_unique<Keys>(Keys{std::move(file), {}, {}, {}});
  raw_ok_ = true;
  for (const SceneKey& k : scene_keys()) {
    h5t::Table t = k.is_bool ? h5t::Table::open<uint8_t>(root, k.name, row_shape(k))
                             : h5t::Table::open<float>(root, k.name, row_shape(k));
    TDDM_CHECK(t.rows() == n, t.where(), ": ", t.rows(), " samples, but 'frame_index' has ", n);
    if (n > 0) {
      const h5::ChunkLayout& l = t.layout();
      if (l.chunk_rows == 0) fail(t.where(), ": not chunked (samples must be stored in chunks)");
      if (!l.whole_rows) fail(t.where(), ": chunks must span whole samples");
      // A chunk is decoded whole into one buffer per key: a damaged header's chunk size must be
      // a named error here, not an allocation in read_chunk (decode_chunk's own limit).
      const double chunk_bytes = double(l.chunk_rows) * double(elements(k) * (k.is_bool ? 1 : 4));
      if (chunk_bytes > double(h5::kMaxChunkBytes))
        fail(t.where(), ": chunks of ", l.chunk_rows, " samples (", chunk_bytes / 1e9,
             " GB) are larger than the 1 GiB a chunk may decode to (corrupt header?)");
      TDDM_CHECK(chunk_ == 0 || int64_t(l.chunk_rows) == chunk_, t.where(), ": chunks of ", l.chunk_rows,
                 " samples, other keys use ", chunk_);
      chunk_ = int64_t(l.chunk_rows);
      raw_ok_ = raw_ok_ && l.decodable;
    }
    keys->elem_size.push_back(k.is_bool ? 1 : 4);
    keys->row_elems.push_back(elements(k));
    keys->tables.push_back(std::move(t));
  }
  if (chunk_ == 0) chunk_ = 64;
  keys_ = std::move(keys);
}

SceneDataset::~SceneDataset() = default;

void SceneDataset::decode_raw(size_t k, int64_t c, int64_t rows, uint8_t* out) const {
  // Per-thread scratch buffers: decoding a chunk then touches no fresh pages.
  thread_local std::vector<uint8_t> a, b;
  int64_t hdf5_ns = 0;
  struct AddTime {  // counted even when the chunk turns out bad
    std::atomic<int64_t>& total;
    int64_t& ns;
    ~AddTime() { total += ns; }
  } add_time{hdf5_ns_, hdf5_ns};
  keys_->tables[k].decode_chunk(hsize_t(c), a, b, &hdf5_ns);
  std::memcpy(out, a.data(), size_t(rows) * keys_->row_elems[k] * keys_->elem_size[k]);
}

namespace {

// Index of the first non-finite float (exponent bits all ones), or n. The OR-reduction runs
// branch-free over the whole buffer; only a bad buffer is scanned again to find the culprit.
size_t first_non_finite(const float* v, size_t n) {
  const uint32_t* bits = reinterpret_cast<const uint32_t*>(v);
  uint32_t any = 0;
  for (size_t i = 0; i < n; ++i) any |= uint32_t((bits[i] & 0x7f800000u) == 0x7f800000u);
  if (!any) return n;
  for (size_t i = 0; i < n; ++i)
    if ((bits[i] & 0x7f800000u) == 0x7f800000u) return i;
  return n;
}

size_t first_bad_flag(const uint8_t* v, size_t n) {
  uint8_t any = 0;
  for (size_t i = 0; i < n; ++i) any |= uint8_t(v[i] > 1);
  if (!any) return n;
  for (size_t i = 0; i < n; ++i)
    if (v[i] > 1) return i;
  return n;
}

}  // namespace

std::shared_ptr<const SceneChunk> SceneDataset::read_chunk(int64_t c, ChunkReadMode mode) const {
  h5::silence_errors();  // called from the loader's workers too (HDF5 keeps the setting per thread)
  TDDM_CHECK(c >= 0 && c < num_chunks(), path_, ": chunk ", c, " out of range (", num_chunks(), " chunks)");
  const int64_t t0 = now_ns();
  struct AddTime {  // counted even when the chunk turns out bad
    std::atomic<int64_t>& total;
    int64_t t0;
    ~AddTime() { total += now_ns() - t0; }
  } add_time{total_ns_, t0};
  auto chunk = std::make_shared<SceneChunk>();
  chunk->first = c * chunk_;
  chunk->count = std::min(chunk_, size() - chunk->first);
  const auto& keys = scene_keys();
  chunk->keys.resize(keys.size());
  for (size_t k = 0; k < keys.size(); ++k) {
    std::vector<uint8_t>& buf = chunk->keys[k];
    buf.resize(size_t(chunk->count) * keys_->row_elems[k] * keys_->elem_size[k]);
    if (mode == ChunkReadMode::Raw && raw_ok_) decode_raw(k, c, chunk->count, buf.data());
    else {
      const int64_t h0 = now_ns();
      keys_->tables[k].read_hdf5(hsize_t(chunk->first), hsize_t(chunk->count), buf.data());
      hdf5_ns_ += now_ns() - h0;
    }
    // Every value is checked once, here, so that batches never carry NaN, Inf or a bad flag.
    const size_t n = buf.size() / keys_->elem_size[k];
    const size_t bad = keys[k].is_bool ? first_bad_flag(buf.data(), n)
                                       : first_non_finite(reinterpret_cast<const float*>(buf.data()), n);
    if (bad < n) {
      const int64_t sample = chunk->first + int64_t(bad / keys_->row_elems[k]);
      fail(path_, ": key '", keys[k].name, "': sample ", sample, " (scenario '", scenario_id_[sample], "' frame ",
           frame_index_[sample], ") has ", keys[k].is_bool ? "a flag other than 0/1" : "a non-finite value");
    }
  }
  decoded_ += chunk->count;
  return chunk;
}

SceneSample SceneDataset::sample_from(const SceneChunk& chunk, int64_t i) const {
  TDDM_CHECK(i >= chunk.first && i < chunk.first + chunk.count, path_, ": sample ", i, " not in chunk");
  SceneSample s;
  const auto& keys = scene_keys();
  for (size_t k = 0; k < keys.size(); ++k) {
    const size_t n = keys_->row_elems[k];
    if (keys[k].is_bool) s.bools(keys[k].name)->assign(chunk.bools(k, i), chunk.bools(k, i) + n);
    else s.floats(keys[k].name)->assign(chunk.floats(k, i), chunk.floats(k, i) + n);
  }
  s.scenario_id = scenario_id_[i];
  s.scenario_type = scenario_type_[i];
  s.frame_index = frame_index_[i];
  return s;
}

SceneDataset::Timing SceneDataset::timing() const {
  return {double(total_ns_) * 1e-9, double(hdf5_ns_) * 1e-9, int64_t(decoded_)};
}

SceneSample SceneDataset::read(int64_t index) const {
  TDDM_CHECK(index >= 0 && index < size(), path_, ": sample ", index, " out of range (", size(), " samples)");
  return sample_from(*read_chunk(chunk_of(index)), index);
}

}  // namespace tddm::data
