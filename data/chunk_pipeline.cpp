#include "data/chunk_pipeline.h"

#include "util/h5.h"

#include "util/chunk_codec.h"
#include "util/error.h"
#include "util/threads.h"

namespace tddm::data {

ChunkPipeline::ChunkPipeline(int threads, int deflate) : deflate_(deflate) {
  const int n = threads > 0 ? checked_threads(threads, "threads") : std::max(1, num_threads());
  max_in_flight_ = uint64_t(4 * n);
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { work(); });
}

ChunkPipeline::~ChunkPipeline() {
  {
    std::unique_lock<std::mutex> lock(mu_);
    space_cv_.wait(lock, [&] { return in_flight_ == 0; });
    stop_ = true;
  }
  queue_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void ChunkPipeline::rethrow_locked() {
  if (!error_.empty()) fail(error_);
}

void ChunkPipeline::submit(hid_t ds, std::vector<hsize_t> offset, std::vector<uint8_t> raw, size_t elem_size,
                           std::string where) {
  std::unique_lock<std::mutex> lock(mu_);
  space_cv_.wait(lock, [&] { return in_flight_ < max_in_flight_ || !error_.empty(); });
  rethrow_locked();
  queue_.push_back({next_ticket_++, ds, std::move(offset), std::move(raw), elem_size, std::move(where)});
  ++in_flight_;
  queue_cv_.notify_one();
}

void ChunkPipeline::finish() {
  std::unique_lock<std::mutex> lock(mu_);
  space_cv_.wait(lock, [&] { return in_flight_ == 0; });
  rethrow_locked();
}

void ChunkPipeline::work() {
  h5::silence_errors();  // a failed write (full disk) is reported once, as our own one line
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      queue_cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    // Encode outside every lock: this is the part that runs in parallel. An error is kept, never
    // thrown on this thread (that would terminate the process), and reported by submit() or finish();
    // chunks take their turn in ticket order, so the error reported is the first chunk's.
    std::vector<uint8_t> packed;
    std::string encode_error;
    try {
      std::vector<uint8_t> shuffled(job.raw.size());
      codec::shuffle(job.raw.data(), shuffled.data(), job.raw.size(), job.elem_size);
      packed = codec::deflate(shuffled.data(), shuffled.size(), deflate_);
    } catch (const std::exception& e) {
      encode_error = cat(job.where, ": ", e.what());
    }
    std::unique_lock<std::mutex> lock(mu_);
    turn_cv_.wait(lock, [&] { return next_to_write_ == job.ticket; });
    if (error_.empty() && !encode_error.empty()) error_ = encode_error;
    if (error_.empty() && H5Dwrite_chunk(job.ds, H5P_DEFAULT, 0, job.offset.data(), packed.size(), packed.data()) < 0)
      error_ = cat(job.where, ": write failed");
    ++next_to_write_;
    --in_flight_;
    turn_cv_.notify_all();
    space_cv_.notify_all();
  }
}

}  // namespace tddm::data
