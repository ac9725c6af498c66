// Row-major GEMM on the backend chosen at build time (CMake option TDDM_OPENBLAS) and, with OpenBLAS,
// at start-up by the kernels OpenBLAS picks for this CPU (blas_kernels_as_wide_as_build).
//   C [m, n] = beta C + op(A) op(B);  op(A) = A [m, k], or A^T with A stored [k, m]; likewise B.
// OpenBLAS backend: one single-threaded call per fixed tile of C, the tiles in parallel. Each
//   element of C is one call's whole k-sum and the tiling depends on the shape only, so the bits do
//   not depend on the thread count (OpenBLAS's own threading splits differently at each count and
//   changes them). At the model's shapes it runs 1.2-1.4x Eigen's speed (docs/performance.md).
// Eigen backend: the same tiles on single-threaded Eigen products (EIGEN_DONT_PARALLELIZE: all
//   threading is the kernels' parallel_for).
// Register tiles (autograd/tile_gemm.h) where they win: beside OpenBLAS, C = A B and A B^T with
//   k, n <= 384 (the mixers' and MLPs' small operands); beside Eigen, every linear shape, weight
//   gradients included, with k in blocks of 128 where it is long. Each element is still one k-sum
//   in order, so the bits stay independent of the thread count.
#pragma once
#include <cstdint>
#include <string>

namespace tddm::ag {

template <class T>
void gemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const T* A, const T* B, T beta, T* C);

// The Eigen path whatever the build, register tiles never: bench peak measures both libraries.
template <class T>
void gemm_eigen(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const T* A, const T* B, T beta, T* C);

// Whether OpenBLAS's kernels for this CPU (openblas_get_corename(): "Haswell", "SkylakeX", ...) are
// as wide as this build's vectors. Debian 12's OpenBLAS 0.3.21 knows no AVX-512 EPYC and runs its Haswell
// (AVX2) kernels there: 124 GFLOP/s against Eigen's AVX-512 183 on one core, so an AVX-512 build
// keeps Eigen unless OpenBLAS has AVX-512 kernels for the CPU too. Fixed per machine, like the ISA.
bool blas_kernels_as_wide_as_build(const std::string& corename);

// "OpenBLAS 0.3.21, one thread per tile" or "eigen 3.4.0": what `tddm bench` prints beside its figures.
const char* gemm_backend();

}  // namespace tddm::ag
