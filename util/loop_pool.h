// The worker pool behind the kernels' parallel loops (autograd/kernels.h: parallel_for), built to
// stay fast when another process holds one of the cores, as it always does for a planner embedded in
// a driving stack. An OpenMP team ends every loop at a barrier that waits for every thread, so one
// thread the OS has descheduled stalls each loop for a time slice (a 2-thread batch-1 forward took
// 904 ms under such load against 6.8 ms on 1 thread). Here:
//   - the loop is cut into blocks that the calling thread and the workers claim from one counter, and
//     the call returns when every block is done: a worker that never got the CPU is not waited for;
//   - a worker descheduled while it holds a block does make the caller wait; when that wait is long
//     (a time slice, not the microseconds of a normal join), loops run on the caller alone for the
//     next 50 ms and then try the workers again.
// Which thread runs a block never changes what the block computes, so the bits do not depend on it.
#pragma once
#include <omp.h>

#include <cstdint>

namespace tddm {

class LoopPool {
 public:
  using Fn = void (*)(void* ctx, int64_t begin, int64_t end);
  static LoopPool& get();

  // fn(ctx, begin, end) over blocks covering [0, n), on the caller and up to threads - 1 workers.
  // Returns false without running anything when the pool serves another caller's loop, or while it
  // backs off after a stall: the caller then runs the loop itself.
  bool run(int64_t n, int64_t blocks, int threads, Fn fn, void* ctx);

  // Loops since the start that waited a time slice for a descheduled worker (bench plan --load).
  int64_t stalls() const;

  LoopPool(const LoopPool&) = delete;
  LoopPool& operator=(const LoopPool&) = delete;

 private:
  LoopPool();
  ~LoopPool();
  struct State;
  State* s_;
};

// True on a thread while it runs a pool loop's block: a loop inside it runs serially.
bool in_pool_loop();

// f(i) for i in [0, n) in `blocks` blocks on the pool (the one trampoline from LoopPool's function
// pointer to a callable). Returns false, running nothing, where the pool cannot take the loop: inside a
// pool loop or an OpenMP team (the caller then runs it serially), or when LoopPool::run refuses it.
template <class F>
bool run_on_pool(int64_t n, int64_t blocks, int threads, F& f) {
  if (n <= 1 || threads <= 1 || omp_in_parallel() || in_pool_loop()) return false;
  auto run_block = [](void* ctx, int64_t begin, int64_t end) {
    auto& fn = *static_cast<F*>(ctx);
    for (int64_t i = begin; i < end; ++i) fn(i);
  };
  return LoopPool::get().run(n, blocks, threads, run_block, &f);
}

// f(i) for i in [0, n), item i as one block, on the caller and up to threads - 1 of the pool's workers
// (serially with one thread, inside a pool loop or an OpenMP team, or when the pool is taken): for a
// few coarse items such as a planner's proposals. What f(i) computes must not depend on the thread.
template <class F>
void for_each_item(int64_t n, int threads, F&& f) {
  if (run_on_pool(n, n, threads, f)) return;
  for (int64_t i = 0; i < n; ++i) f(i);
}

}  // namespace tddm
