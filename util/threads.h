// One place that sets the thread count for both OpenMP loops and Eigen's GEMMs, and bounds it.
#pragma once
#include <chrono>
#include <string>

namespace tddm {

// The most threads any option may ask for: max(64, 4 x this machine's hardware threads). Far more
// than that only exhausts the process (libgomp segfaults near 100 000) and is never faster.
int max_threads();
// n itself when 0 <= n <= max_threads() (0: the default); otherwise an error naming `what` and the limit.
int checked_threads(int n, const std::string& what);

// n <= 0 keeps the default (all cores, or OMP_NUM_THREADS); n above max_threads() is an error.
void set_num_threads(int n);
int num_threads();

class Timer {
 public:
  Timer() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
  double ms() const { return seconds() * 1e3; }
  void reset() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace tddm
