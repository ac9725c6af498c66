// Scene-tensor datasets: one HDF5 file per split, one dataset per key of docs/scene-tensors.md with a leading
// sample axis, raw units, float32 (bools uint8), chunked by samples and compressed. Per sample also
// `scenario_id`, `scenario_type` (strings) and `frame_index` (int64). Layout: docs/scene-tensors.md.
//
//   SceneDatasetWriter w("train.h5");  w.add(sample); ...  w.close();   // atomic: temp + rename
//   SceneDataset d("train.h5");        // validates every key on open
//   SceneSample s = d.read(123);
//   auto chunk = d.read_chunk(1, ChunkReadMode::Raw);   // samples [64, 128) decoded at once
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/scene.h"

namespace tddm::data {

constexpr int64_t kSceneSchemaVersion = 1;
inline constexpr const char* kSceneFormat = "tddm.scenes";

struct SceneWriteOptions {
  int64_t chunk_samples = 64;  // 64-256: the unit of random access
  int deflate = 1;   // zlib level (1: 6x smaller than raw; higher levels gain little and cost much)
  int threads = 0;   // compression threads, 0 = one per core; the file does not depend on it
};

// Checks that a sample has every key at its shape with finite values and 0/1 bools; throws naming
// `where`, the key and the sample.
void check_sample(const SceneSample& s, const std::string& where);

class SceneDatasetWriter {
 public:
  explicit SceneDatasetWriter(const std::string& path, const SceneWriteOptions& opt = {});
  ~SceneDatasetWriter();  // without close(): the temporary is removed
  SceneDatasetWriter(const SceneDatasetWriter&) = delete;
  SceneDatasetWriter& operator=(const SceneDatasetWriter&) = delete;
  void add(const SceneSample& s);  // check_sample first
  void close();
  int64_t count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// How a chunk's bytes are decoded: by HDF5 (H5Dread, decompressed under HDF5's global lock) or by
// reading the stored bytes (H5Dread_chunk) and decompressing them here, outside the lock.
enum class ChunkReadMode { Hdf5, Raw };

// Every key of a run of consecutive samples, decoded and checked (finite floats, 0/1 bools).
struct SceneChunk {
  int64_t first = 0, count = 0;              // samples [first, first + count)
  std::vector<std::vector<uint8_t>> keys;    // per key of scene_keys(): count * elements, stored type
  // Pointer to sample i (absolute index) of key k, as float (float keys) or uint8 (bool keys).
  const float* floats(size_t k, int64_t i) const;
  const uint8_t* bools(size_t k, int64_t i) const;
  size_t bytes() const;
};

class SceneDataset {
 public:
  explicit SceneDataset(const std::string& path);
  ~SceneDataset();
  SceneDataset(const SceneDataset&) = delete;
  SceneDataset& operator=(const SceneDataset&) = delete;

  const std::string& path() const { return path_; }
  int64_t size() const { return int64_t(frame_index_.size()); }
  int64_t chunk_samples() const { return chunk_; }
  int64_t num_chunks() const { return size() == 0 ? 0 : (size() + chunk_ - 1) / chunk_; }
  int64_t chunk_of(int64_t sample) const { return sample / chunk_; }
  const std::vector<std::string>& scenario_ids() const { return scenario_id_; }
  const std::vector<std::string>& scenario_types() const { return scenario_type_; }
  const std::vector<int64_t>& frame_indices() const { return frame_index_; }
  // True when every key uses only the shuffle and deflate filters, so Raw mode can decode it.
  bool raw_decodable() const { return raw_ok_; }

  // Decodes chunk c; thread-safe. Raw falls back to Hdf5 when !raw_decodable().
  std::shared_ptr<const SceneChunk> read_chunk(int64_t c, ChunkReadMode mode = ChunkReadMode::Raw) const;
  // One sample (decodes its chunk).
  SceneSample read(int64_t index) const;
  // Copies sample i of a decoded chunk into a SceneSample (with its ids).
  SceneSample sample_from(const SceneChunk& chunk, int64_t i) const;

  // Time spent in read_chunk, and the part of it inside HDF5 calls (which hold HDF5's global lock):
  // their ratio bounds what more workers can gain (Amdahl). Summed over all threads.
  struct Timing {
    double total_s = 0, in_hdf5_s = 0;
    int64_t samples = 0;  // decoded
  };
  Timing timing() const;

 private:
  struct Keys;
  void decode_raw(size_t k, int64_t c, int64_t rows, uint8_t* out) const;
  std::string path_;
  int64_t chunk_ = 0;
  bool raw_ok_ = false;
  std::vector<std::string> scenario_id_, scenario_type_;
  std::vector<int64_t> frame_index_;
  std::unique_ptr<Keys> keys_;
  mutable std::atomic<int64_t> total_ns_{0}, hdf5_ns_{0}, decoded_{0};
};

}  // namespace tddm::data
