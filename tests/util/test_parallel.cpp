#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "util/error.h"
#include "util/parallel.h"

using namespace tddm;

namespace {

// The message parallel_for_ordered rethrows ("" if none).
template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ParallelForOrdered, RunsEveryItemOnce) {
  for (int threads : {1, 2, 4}) {
    std::vector<int> hits(1000, 0);
    parallel_for_ordered(int64_t(hits.size()), threads, [&](int64_t i) { ++hits[size_t(i)]; });
    EXPECT_EQ(hits, std::vector<int>(1000, 1)) << threads;
  }
}

TEST(ParallelForOrdered, ReportsTheLowestFailingIndexWhateverTheThreads) {
  // Item 40 fails fast, item 7 fails after a pause: a first-come report would often name 40.
  for (int threads : {1, 2, 3, 8})
    for (int rep = 0; rep < 5; ++rep) {
      const std::string e = error_of([&] {
        parallel_for_ordered(200, threads, [](int64_t i) {
          if (i == 7) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            fail("item ", i);
          }
          if (i == 40 || i == 120) fail("item ", i);
        });
      });
      EXPECT_EQ(e, "item 7") << threads << " threads";
    }
}

TEST(ParallelForOrdered, KeepsTheErrorTypeAndSkipsWorkAboveIt) {
  std::atomic<int64_t> ran_above{0};
  try {
    parallel_for_ordered(100000, 2, [&](int64_t i) {
      if (i == 3) throw std::invalid_argument("bad item 3");
      if (i > 1000) {  // slow items: a loop that did not stop would take seconds to run them all
        ++ran_above;
        std::this_thread::sleep_for(std::chrono::microseconds(20));
      }
    });
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "bad item 3");
  }
  EXPECT_LT(ran_above.load(), 1000);  // stopped soon after, not all 100 000
}

TEST(ParallelForOrdered, PerThreadStateAndItsSetupError) {
  std::vector<int64_t> out(50, -1);
  parallel_for_ordered(
      50, 3, [] { return std::make_unique<int64_t>(10); }, [&](int64_t i, int64_t& base) { out[size_t(i)] = base + i; });
  for (int64_t i = 0; i < 50; ++i) EXPECT_EQ(out[size_t(i)], 10 + i);
  // A state that cannot be made wins over any item's error, and no item runs on that thread.
  std::atomic<int> made{0};
  const std::string e = error_of([&] {
    parallel_for_ordered(
        50, 2,
        [&]() -> std::unique_ptr<int> {
          if (made++ == 0) fail("cannot open the model");
          return std::make_unique<int>(0);
        },
        [](int64_t i, int&) {
          if (i == 0) fail("item 0");
        });
  });
  EXPECT_EQ(e, "cannot open the model");
}

TEST(Threads, CountsBeyondTheLimitAreRefusedNamingIt) {
  EXPECT_GE(max_threads(), 64);
  EXPECT_EQ(checked_threads(0, "--jobs"), 0);
  EXPECT_EQ(checked_threads(max_threads(), "--jobs"), max_threads());
  EXPECT_NE(error_of([] { checked_threads(100000, "--jobs"); }).find("--jobs 100000: must lie in [0, "), std::string::npos);
  EXPECT_NE(error_of([] { checked_threads(-1, "--jobs"); }).find("--jobs -1"), std::string::npos);
  EXPECT_NE(error_of([] { set_num_threads(100000); }).find("threads 100000"), std::string::npos);
  // The parallel loop refuses before it starts a team (no item runs).
  int ran = 0;
  EXPECT_NE(error_of([&] { parallel_for_ordered(4, 100000, [&](int64_t) { ++ran; }); }).find("threads 100000"), std::string::npos);
  EXPECT_EQ(ran, 0);
}
