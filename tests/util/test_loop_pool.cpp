// util/loop_pool.h: every index once whatever the blocks and threads, nested loops serial, errors
// reach the caller, and a worker held up inside a block is waited for, counted as a stall and
// followed by loops on the caller alone.
#include <gtest/gtest.h>
#include <omp.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "autograd/kernels.h"
#include "util/loop_pool.h"

namespace tddm {
namespace {

struct Counts {
  std::vector<std::atomic<int>> hits;
  explicit Counts(int64_t n) : hits(size_t(n)) {}
};

void count_block(void* ctx, int64_t begin, int64_t end) {
  auto& c = *static_cast<Counts*>(ctx);
  for (int64_t i = begin; i < end; ++i) c.hits[size_t(i)]++;
}

// Waits out any back-off left by an earlier test.
void settle() { std::this_thread::sleep_for(std::chrono::milliseconds(60)); }

TEST(LoopPool, RunsEveryIndexExactlyOnce) {
  settle();
  for (int64_t n : {2, 3, 17, 64, 1000, 100003})
    for (int64_t blocks : {2, 5, 64})
      for (int threads : {2, 3, 4}) {
        Counts c(n);
        // A loop that stalls (the OS took a worker off its core: the suite shares the machine) backs
        // the pool off for 50 ms by design, and the next loop is refused; refused ones run nothing.
        bool ran = false;
        for (int tries = 0; !ran && tries < 20; ++tries) {
          if (tries > 0) settle();
          ran = LoopPool::get().run(n, std::min(n, blocks), threads, count_block, &c);
        }
        ASSERT_TRUE(ran) << "the pool refused a loop 20 times in a row with nobody else using it";
        for (int64_t i = 0; i < n; ++i) ASSERT_EQ(c.hits[size_t(i)].load(), 1) << "n " << n << " blocks " << blocks << " index " << i;
      }
}

// for_each_item: each item once as its own block, on one thread or two, and inside another pool
// loop's block every inner item still runs (serially, on that block's thread).
TEST(LoopPool, ForEachItemRunsEveryItemOnceAlsoNested) {
  settle();
  for (int threads : {1, 2})
    for (int64_t n : {0, 1, 2, 15, 45}) {
      Counts c(n);
      for_each_item(n, threads, [&](int64_t i) { c.hits[size_t(i)]++; });
      for (int64_t i = 0; i < n; ++i) ASSERT_EQ(c.hits[size_t(i)].load(), 1) << "threads " << threads << " item " << i;
    }
  Counts inner(6 * 5);
  for_each_item(6, 2, [&](int64_t i) { for_each_item(5, 2, [&](int64_t j) { inner.hits[size_t(i * 5 + j)]++; }); });
  for (int64_t k = 0; k < 30; ++k) ASSERT_EQ(inner.hits[size_t(k)].load(), 1) << "item " << k;
}

TEST(LoopPool, ALoopInsideABlockRunsSerially) {
  settle();
  std::atomic<int> nested_parallel{0}, inner_calls{0};
  const int restore = omp_get_max_threads();
  omp_set_num_threads(2);  // the suite runs with OMP_NUM_THREADS=1
  ag::parallel_for(8, int64_t(1) << 20, [&](int64_t) {
    if (!in_pool_loop()) nested_parallel++;
    // Inside a block the inner loop must not hand out blocks (it would wait on the busy pool).
    ag::parallel_for(4, int64_t(1) << 20, [&](int64_t) {
      inner_calls++;
      if (!in_pool_loop()) nested_parallel++;
    });
  });
  omp_set_num_threads(restore);
  EXPECT_EQ(inner_calls.load(), 32);
  EXPECT_EQ(nested_parallel.load(), 0) << "parallel_for ran a block outside the pool with two threads available";
}

TEST(LoopPool, AnErrorInABlockReachesTheCaller) {
  settle();
  struct Ctx {
    static void fn(void*, int64_t begin, int64_t) {
      if (begin == 0) throw std::runtime_error("block 0 failed");
    }
  };
  EXPECT_THROW(LoopPool::get().run(100, 10, 2, Ctx::fn, nullptr), std::runtime_error);
  Counts c(10);  // the pool is usable afterwards
  EXPECT_TRUE(LoopPool::get().run(10, 2, 2, count_block, &c));
}

TEST(LoopPool, AWorkerHeldUpInABlockIsAStallAndLoopsStayOnTheCallerAWhile) {
  settle();
  struct Ctx {
    std::thread::id caller = std::this_thread::get_id();
    std::atomic<int> worker_blocks{0};
    static void fn(void* p, int64_t, int64_t) {
      auto& c = *static_cast<Ctx*>(p);
      if (std::this_thread::get_id() == c.caller) {  // the caller waits (2 s at most) for the worker to join
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
        while (c.worker_blocks.load() == 0 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
      } else if (c.worker_blocks++ == 0) {  // the worker's first block: held up 30 ms, a time slice or more
        std::this_thread::sleep_for(std::chrono::milliseconds(30));
      }
    }
  } ctx;
  const int64_t before = LoopPool::get().stalls();
  ASSERT_TRUE(LoopPool::get().run(64, 64, 2, Ctx::fn, &ctx));
  ASSERT_GT(ctx.worker_blocks.load(), 0) << "the worker never took a block in 2 s";
  EXPECT_EQ(LoopPool::get().stalls(), before + 1);
  Counts c(10);
  EXPECT_FALSE(LoopPool::get().run(10, 2, 2, count_block, &c)) << "no back-off after a stall";
  settle();
  EXPECT_TRUE(LoopPool::get().run(10, 2, 2, count_block, &c)) << "the back-off did not end";
}

}  // namespace
}  // namespace tddm
