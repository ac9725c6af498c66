// Row-major GEMM on the backend chosen at build time (CMake option TDDM_OPENBLAS).
//   C [m, n] = beta C + op(A) op(B);  op(A) = A [m, k], or A^T with A stored [k, m]; likewise B.
// OpenBLAS backend: one single-threaded call per fixed tile of C, the tiles in parallel. Each
//   element of C is one call's whole k-sum and the tiling depends on the shape only, so the bits do
//   not depend on the thread count (OpenBLAS's own threading splits differently at each count and
//   changes them). At the model's shapes it runs 1.2-1.4x Eigen's speed (docs/performance.md).
// Eigen backend: the same tiles on single-threaded Eigen products (EIGEN_DONT_PARALLELIZE: all
//   threading is the kernels' parallel_for).
// Either way, C = A B and A B^T with k, n <= 384 (the mixers' and MLPs' small operands) run on the
//   register tiles of autograd/tile_gemm.h, which beat both libraries there; each element is still
//   one k-sum in order, so the bits stay independent of the thread count.
#pragma once
#include <cstdint>

namespace tddm::ag {

template <class T>
void gemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const T* A, const T* B, T beta, T* C);

// The Eigen path whatever the build, register tiles never: bench peak measures both libraries.
template <class T>
void gemm_eigen(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const T* A, const T* B, T beta, T* C);

// "OpenBLAS 0.3.21, one thread per tile" or "eigen 3.4.0": what `tddm bench` prints beside its figures.
const char* gemm_backend();

}  // namespace tddm::ag
