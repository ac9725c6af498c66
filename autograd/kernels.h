// Shared kernel helpers: Eigen views over raw buffers, parallel loops that never nest, and row
// reductions that give the same bits whatever the thread count.
#pragma once
#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <type_traits>
#include <vector>

#include "util/loop_pool.h"

namespace tddm::ag {

template <class T>
using MatMap = Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
template <class T>
using ConstMatMap = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
template <class T>
using RowVecMap = Eigen::Map<Eigen::Matrix<T, 1, Eigen::Dynamic>>;

// Runs f(i) for i in [0, n), in parallel when the work (n * cost_per_item) is worth it and we are
// not already inside a parallel loop or an OpenMP team (nesting oversubscribes the two cores). The
// parallel loop runs on util/loop_pool.h's pool, which does not stall when another process holds a
// core; which thread runs an index never changes what it computes.
template <class F>
void parallel_for(int64_t n, int64_t cost_per_item, F&& f) {
  // ~50-100 us of work: below that handing out blocks costs more than it saves.
  constexpr int64_t kWorthIt = int64_t(1) << 17, kBlockCost = int64_t(1) << 15, kMaxBlocks = 64;
  const int64_t work = n * std::max<int64_t>(1, cost_per_item);
  const int threads = omp_get_max_threads();
  if (work >= kWorthIt) {
    // Blocks of about kBlockCost each, at least one per thread and at most kMaxBlocks: small blocks
    // bound how long the caller waits for a worker descheduled in the middle of one.
    const int64_t blocks = std::min({n, kMaxBlocks, std::max<int64_t>(threads, work / kBlockCost)});
    if (run_on_pool(n, blocks, threads, f)) return;
  }
  for (int64_t i = 0; i < n; ++i) f(i);
}

// Fixed-size row chunks for reductions: partial sums per chunk (in parallel), then the chunks are
// added in order. The chunking does not depend on the thread count, so neither do the bits.
constexpr int64_t kReduceChunkRows = 64;

template <class T>
std::vector<T>& reduce_scratch(size_t n) {
  thread_local std::vector<T> scratch;
  if (scratch.size() < n) scratch.resize(n);
  return scratch;
}

// out[c] += sum_r row_value(r, c) for a row-major matrix view, deterministic.
// row_fn(r, acc) adds row r's contribution into acc[0..cols).
template <class T, class RowFn>
void chunked_column_reduce(int64_t rows, int64_t cols, T* out, RowFn&& row_fn) {
  const int64_t chunks = (rows + kReduceChunkRows - 1) / kReduceChunkRows;
  if (chunks <= 1) {
    for (int64_t r = 0; r < rows; ++r) row_fn(r, out);
    return;
  }
  std::vector<T>& partial = reduce_scratch<T>(size_t(chunks * cols));
  T* part = partial.data();
  parallel_for(chunks, kReduceChunkRows * cols, [&](int64_t c) {
    T* acc = part + c * cols;
    std::fill(acc, acc + cols, T(0));
    const int64_t r1 = std::min(rows, (c + 1) * kReduceChunkRows);
    for (int64_t r = c * kReduceChunkRows; r < r1; ++r) row_fn(r, acc);
  });
  for (int64_t c = 0; c < chunks; ++c)
    for (int64_t j = 0; j < cols; ++j) out[j] += part[c * cols + j];
}

// out[c] += sum_r x[r, c].
template <class T>
void column_sum_accumulate(const T* x, int64_t rows, int64_t cols, T* out) {
  chunked_column_reduce<T>(rows, cols, out, [&](int64_t r, T* acc) {
    const T* row = x + r * cols;
    for (int64_t j = 0; j < cols; ++j) acc[j] += row[j];
  });
}

}  // namespace tddm::ag
