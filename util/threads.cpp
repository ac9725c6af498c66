#include "util/threads.h"

#include <omp.h>

#include <algorithm>
#include <thread>

#include "util/error.h"

namespace tddm {

int max_threads() { return std::max(64, 4 * int(std::max(1u, std::thread::hardware_concurrency()))); }

int checked_threads(int n, const std::string& what) {
  TDDM_CHECK(n >= 0 && n <= max_threads(), what, " ", n, ": must lie in [0, ", max_threads(),
             "] (0 = all cores; the limit is max(64, 4 x this machine's ", std::thread::hardware_concurrency(),
             " hardware threads))");
  return n;
}

// Only the OpenMP setting of the calling thread: the kernels' parallel_for (util/loop_pool.h) and the
// OpenMP loops follow omp_get_max_threads(); Eigen starts no threads of its own (EIGEN_DONT_PARALLELIZE).
void set_num_threads(int n) {
  if (n <= 0) return;
  omp_set_num_threads(checked_threads(n, "threads"));
}

int num_threads() { return omp_get_max_threads(); }

}  // namespace tddm
