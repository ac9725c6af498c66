// Parallel chunk compression for the writers. HDF5 compresses chunks under its global lock, one at a
// time; a pipeline instead shuffles and deflates full chunks on its own threads (util/chunk_codec.h)
// and stores the encoded bytes with H5Dwrite_chunk, in submission order, so the file is byte-for-byte
// the same whatever the thread count. Readers see ordinary shuffle + deflate datasets.
#pragma once
#include <hdf5.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace tddm::data {

class ChunkPipeline {
 public:
  // threads <= 0: one per core. deflate: zlib level used for every chunk.
  ChunkPipeline(int threads, int deflate);
  ~ChunkPipeline();  // waits for queued chunks (errors are dropped: call finish() to see them)
  ChunkPipeline(const ChunkPipeline&) = delete;
  ChunkPipeline& operator=(const ChunkPipeline&) = delete;

  // Queues one full chunk (raw bytes) of dataset `ds` at row offset `row0`; blocks while too many
  // chunks are in flight. Throws the first error a worker met.
  void submit(hid_t ds, std::vector<hsize_t> offset, std::vector<uint8_t> raw, size_t elem_size, std::string where);
  // Waits until every submitted chunk is written; throws the first error.
  void finish();
  int deflate() const { return deflate_; }

 private:
  struct Job {
    uint64_t ticket;
    hid_t ds;
    std::vector<hsize_t> offset;
    std::vector<uint8_t> raw;
    size_t elem_size;
    std::string where;
  };
  void work();
  void rethrow_locked();

  int deflate_;
  std::mutex mu_;
  std::condition_variable queue_cv_, turn_cv_, space_cv_;
  std::deque<Job> queue_;
  uint64_t next_ticket_ = 0, next_to_write_ = 0, in_flight_ = 0, max_in_flight_ = 0;
  bool stop_ = false;
  std::string error_;
  std::vector<std::thread> threads_;
};

}  // namespace tddm::data
