// One parallel loop that keeps errors: OpenMP must not let an exception leave a parallel region (the
// process terminates), and which of several errors is reported must not depend on thread timing.
//
//   parallel_for_ordered(n, jobs, [&](int64_t i) { out[i] = work(i); });
//   parallel_for_ordered(n, jobs, [] { return make_planner(); },            // one state per thread
//                        [&](int64_t i, Planner& p) { out[i] = p.plan(i); });
//
// Items are handed out one at a time in index order (schedule dynamic, 1). After an error, items above
// it are skipped and those below it still run, so the error rethrown is the one of the lowest failing
// index whatever the thread count. A failure to make a thread's state is reported before any item's.
#pragma once
#include <atomic>
#include <cstdint>
#include <limits>
#include <exception>
#include <mutex>
#include <utility>

#include <omp.h>

#include "util/threads.h"

namespace tddm {

namespace detail {

// The error of the lowest index seen so far (index -1: a thread's state could not be made).
class FirstError {
 public:
  void keep(int64_t index, std::exception_ptr e) {
    std::lock_guard<std::mutex> lock(mu_);
    if (index < lowest_.load()) error_ = std::move(e), lowest_.store(index);
  }
  // Whether item i may be skipped: an item below it failed. Items below the lowest failure still run,
  // even when handed out before it and started after it, so the lowest failure is always seen.
  bool skip(int64_t i) const { return i > lowest_.load(std::memory_order_relaxed); }
  void rethrow() const {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::mutex mu_;
  std::exception_ptr error_;
  std::atomic<int64_t> lowest_{std::numeric_limits<int64_t>::max()};
};

inline int team_size(int threads) { return threads > 0 ? checked_threads(threads, "threads") : omp_get_max_threads(); }

}  // namespace detail

// body(i) for i in [0, n) on `threads` threads (<= 0: OpenMP's current default).
template <class Body>
void parallel_for_ordered(int64_t n, int threads, Body&& body) {
  detail::FirstError error;
#pragma omp parallel for schedule(dynamic, 1) num_threads(detail::team_size(threads))
  for (int64_t i = 0; i < n; ++i) {
    if (error.skip(i)) continue;
    try {
      body(i);
    } catch (...) {
      error.keep(i, std::current_exception());
    }
  }
  error.rethrow();
}

// The same with one state per thread: make_state() (returning a std::unique_ptr, say) runs once on
// each thread, then body(i, *state).
template <class MakeState, class Body>
void parallel_for_ordered(int64_t n, int threads, MakeState&& make_state, Body&& body) {
  detail::FirstError error;
#pragma omp parallel num_threads(detail::team_size(threads))
  {
    bool ready = false;
    decltype(make_state()) state{};
    try {
      state = make_state();
      ready = true;
    } catch (...) {
      error.keep(-1, std::current_exception());
    }
#pragma omp for schedule(dynamic, 1)
    for (int64_t i = 0; i < n; ++i) {
      if (!ready || error.skip(i)) continue;
      try {
        body(i, *state);
      } catch (...) {
        error.keep(i, std::current_exception());
      }
    }
  }
  error.rethrow();
}

}  // namespace tddm
