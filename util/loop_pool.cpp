#include "util/loop_pool.h"

#include <immintrin.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace tddm {

namespace {

thread_local bool t_in_loop = false;

using Clock = std::chrono::steady_clock;

// A worker spins this long for the next loop before it sleeps: the loops of one forward pass come
// microseconds apart; planning calls come 100 ms apart.
constexpr auto kSpin = std::chrono::microseconds(200);
// A join that waits longer than this waited for a descheduled worker (a normal one: microseconds).
constexpr auto kStall = std::chrono::microseconds(500);
// How long loops stay on the caller after a stall.
constexpr auto kBackOff = std::chrono::milliseconds(50);

struct Job {
  LoopPool::Fn fn = nullptr;
  void* ctx = nullptr;
  int64_t n = 0, blocks = 0;
  int max_workers = 0;
  std::atomic<int64_t> next{0}, done{0};
  std::atomic<int> joined{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;

  // Claims and runs blocks until none is left.
  void work() {
    for (int64_t b; (b = next.fetch_add(1, std::memory_order_relaxed)) < blocks;) {
      const int64_t per = (n + blocks - 1) / blocks, begin = b * per, end = std::min(n, begin + per);
      if (begin < end && !failed.load(std::memory_order_relaxed)) {
        try {
          fn(ctx, begin, end);
        } catch (...) {
          if (!failed.exchange(true)) error = std::current_exception();
        }
      }
      done.fetch_add(1, std::memory_order_release);
    }
  }
};

}  // namespace

struct LoopPool::State {
  std::atomic<Job*> current{nullptr};
  std::atomic<uint64_t> generation{0};
  std::atomic<int> active{0};    // workers between looking at `current` and leaving it
  std::atomic<int> sleepers{0};  // workers blocked in generation.wait()
  std::atomic<bool> busy{false}; // one caller's loop at a time
  std::atomic<bool> stop{false};
  std::atomic<int64_t> stalls{0};
  std::atomic<int64_t> back_off_until_ns{0};
  std::mutex grow;
  std::vector<std::thread> workers;

  // `seen`: the generation when the worker was made; a loop published after it is the worker's to join
  // even when the thread starts running only after the publication.
  void worker_main(uint64_t seen) {
    omp_set_num_threads(1);  // anything OpenMP inside a block stays on this thread
    for (;;) {
      uint64_t g = generation.load(std::memory_order_acquire);
      for (auto until = Clock::now() + kSpin; g == seen && !stop.load(std::memory_order_relaxed);) {
        _mm_pause();
        g = generation.load(std::memory_order_acquire);
        if (g == seen && Clock::now() > until) {
          sleepers.fetch_add(1);
          generation.wait(seen);
          sleepers.fetch_sub(1);
          g = generation.load(std::memory_order_acquire);
          until = Clock::now() + kSpin;
        }
      }
      if (stop.load()) return;
      seen = g;
      active.fetch_add(1);  // seq_cst with the caller's store of nullptr: it either sees us or we see nullptr
      if (Job* j = current.load(); j && j->joined.fetch_add(1) < j->max_workers) {
        t_in_loop = true;
        j->work();
        t_in_loop = false;
      }
      active.fetch_sub(1);
    }
  }

  void ensure_workers(int count) {
    std::lock_guard<std::mutex> lock(grow);
    while (int(workers.size()) < count) {
      const uint64_t now = generation.load();
      workers.emplace_back([this, now] { worker_main(now); });
    }
  }
};

LoopPool::LoopPool() : s_(new State) {}

LoopPool::~LoopPool() {
  s_->stop.store(true);
  s_->generation.fetch_add(1);
  s_->generation.notify_all();
  for (auto& t : s_->workers) t.join();
  delete s_;
}

LoopPool& LoopPool::get() {
  static LoopPool pool;
  return pool;
}

int64_t LoopPool::stalls() const { return s_->stalls.load(); }

bool LoopPool::run(int64_t n, int64_t blocks, int threads, Fn fn, void* ctx) {
  State& s = *s_;
  const int64_t now_ns = Clock::now().time_since_epoch().count();
  if (threads < 2 || blocks < 2 || now_ns < s.back_off_until_ns.load(std::memory_order_relaxed)) return false;
  if (s.busy.exchange(true, std::memory_order_acquire)) return false;
  s.ensure_workers(threads - 1);
  Job job;
  job.fn = fn, job.ctx = ctx, job.n = n, job.blocks = blocks, job.max_workers = threads - 1;
  s.current.store(&job);
  // seq_cst, with the worker's sleepers increment before its wait: either it sees the new generation
  // or we see it asleep and wake it.
  s.generation.fetch_add(1);
  if (s.sleepers.load() > 0) s.generation.notify_all();
  t_in_loop = true;
  const auto own_start = Clock::now();
  const int64_t before = job.next.load(std::memory_order_relaxed);
  job.work();
  const auto own = Clock::now() - own_start;
  t_in_loop = false;
  // The caller's blocks: at least one (it claims until none is left), usually about 1 / threads.
  const int64_t own_blocks = std::max<int64_t>(1, std::min(blocks, job.next.load(std::memory_order_relaxed)) - before);
  // Join: blocks a worker still holds. Spin briefly, then yield the core to whoever holds it.
  const auto start = Clock::now();
  for (int spins = 0; job.done.load(std::memory_order_acquire) < blocks; ++spins) {
    if (spins < 2000) _mm_pause();
    else std::this_thread::yield();
  }
  const auto waited = Clock::now() - start;
  s.current.store(nullptr);
  while (s.active.load() != 0) _mm_pause();  // a worker that looked at this job has left it
  // A worker's last block may legitimately take as long as a block takes; waiting well beyond that
  // was waiting for a worker the OS took off its core.
  if (waited > kStall + 3 * own / own_blocks) {
    s.stalls.fetch_add(1);
    s.back_off_until_ns.store((Clock::now() + kBackOff).time_since_epoch().count(), std::memory_order_relaxed);
  }
  s.busy.store(false, std::memory_order_release);
  if (job.error) std::rethrow_exception(job.error);
  return true;
}

bool in_pool_loop() { return t_in_loop; }

}  // namespace tddm
