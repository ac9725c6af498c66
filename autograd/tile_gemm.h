// A small register-blocked GEMM for operands that sit in L1/L2: attention's per-head products (a few
// hundred rows, head widths of 8 to 64) and, through autograd/gemm.cpp's tiles and k blocks, the
// linear layers' products. At these sizes a library GEMM spends much of its time packing and
// dispatching; here the caller packs B once (per head, or per call) and A is read element by element
// (each element is broadcast into a vector register), so A may be any strided view, its transpose
// included, at no cost. Eigen's packet primitives give the vector width and FMA of the build's target
// (AVX2 + FMA: 8 floats or 4 doubles; AVX-512: 16 or 8), so one template serves float and double.
//
//   C [M, N] = A B (or C += A B: tile_gemm_acc),  A(r, k) = A[r * a_row + k * a_col],  B row-major [K, ldb] with N <= ldb,
//   C row-major with row stride ldc >= N. N must be a multiple of tile_lanes<T>() (pad B with zeros).
// The k-sum of every element runs in order k = 0..K-1 in one accumulator: the bits depend on the
// shapes only, never on threads.
#pragma once
#include <Eigen/Core>
#include <cstdint>

namespace tddm::ag {

template <class T>
using TilePacket = typename Eigen::internal::packet_traits<T>::type;

template <class T>
constexpr int64_t tile_lanes() {
  return Eigen::internal::packet_traits<T>::size;
}

// Rounds n up to a whole number of vector lanes (the padded width of packed rows).
template <class T>
constexpr int64_t round_to_lanes(int64_t n) {
  return (n + tile_lanes<T>() - 1) / tile_lanes<T>() * tile_lanes<T>();
}

namespace detail {

// MR rows x NV vectors of C: MR * NV accumulators stay in registers for the whole k loop
// (6 x 2 = 12 of AVX2's 16 vector registers, of AVX-512's 32; one B row's NV vectors and one
// broadcast take the rest).
template <class T, int MR, int NV, bool Acc>
inline void tile_kernel(int64_t K, const T* A, int64_t a_row, int64_t a_col, const T* B, int64_t ldb, T* C,
                        int64_t ldc) {
  namespace ei = Eigen::internal;
  using P = TilePacket<T>;
  constexpr int64_t L = tile_lanes<T>();
  P acc[MR][NV];
  for (int r = 0; r < MR; ++r)
    for (int v = 0; v < NV; ++v) acc[r][v] = Acc ? ei::ploadu<P>(C + r * ldc + v * L) : ei::pset1<P>(T(0));
  for (int64_t k = 0; k < K; ++k) {
    P b[NV];
    for (int v = 0; v < NV; ++v) b[v] = ei::ploadu<P>(B + k * ldb + v * L);
    const T* a = A + k * a_col;
    for (int r = 0; r < MR; ++r) {
      const P ar = ei::pset1<P>(a[r * a_row]);
      for (int v = 0; v < NV; ++v) acc[r][v] = ei::pmadd(ar, b[v], acc[r][v]);
    }
  }
  for (int r = 0; r < MR; ++r)
    for (int v = 0; v < NV; ++v) ei::pstoreu(C + r * ldc + v * L, acc[r][v]);
}

// One band of MR rows across all of N: two-vector column blocks, then a one-vector block.
template <class T, int MR, bool Acc>
inline void tile_band(int64_t N, int64_t K, const T* A, int64_t a_row, int64_t a_col, const T* B, int64_t ldb, T* C,
                      int64_t ldc) {
  constexpr int64_t L = tile_lanes<T>();
  int64_t n = 0;
  for (; n + 2 * L <= N; n += 2 * L) tile_kernel<T, MR, 2, Acc>(K, A, a_row, a_col, B + n, ldb, C + n, ldc);
  for (; n < N; n += L) tile_kernel<T, MR, 1, Acc>(K, A, a_row, a_col, B + n, ldb, C + n, ldc);
}

template <class T, bool Acc>
inline void tile_gemm_impl(int64_t M, int64_t N, int64_t K, const T* A, int64_t a_row, int64_t a_col, const T* B,
                           int64_t ldb, T* C, int64_t ldc) {
  constexpr int MR = 6;
  int64_t m = 0;
  for (; m + MR <= M; m += MR) tile_band<T, MR, Acc>(N, K, A + m * a_row, a_row, a_col, B, ldb, C + m * ldc, ldc);
  const T* a = A + m * a_row;
  T* c = C + m * ldc;
  switch (M - m) {  // the last rows: a band of their own height, so no row is computed twice
    case 5: tile_band<T, 5, Acc>(N, K, a, a_row, a_col, B, ldb, c, ldc); break;
    case 4: tile_band<T, 4, Acc>(N, K, a, a_row, a_col, B, ldb, c, ldc); break;
    case 3: tile_band<T, 3, Acc>(N, K, a, a_row, a_col, B, ldb, c, ldc); break;
    case 2: tile_band<T, 2, Acc>(N, K, a, a_row, a_col, B, ldb, c, ldc); break;
    case 1: tile_band<T, 1, Acc>(N, K, a, a_row, a_col, B, ldb, c, ldc); break;
    default: break;
  }
}

}  // namespace detail

template <class T>
inline void tile_gemm(int64_t M, int64_t N, int64_t K, const T* A, int64_t a_row, int64_t a_col, const T* B,
                      int64_t ldb, T* C, int64_t ldc) {
  detail::tile_gemm_impl<T, false>(M, N, K, A, a_row, a_col, B, ldb, C, ldc);
}

// C += A B: each element's k-sum continues from C's value (k = 0..K-1 in order).
template <class T>
inline void tile_gemm_acc(int64_t M, int64_t N, int64_t K, const T* A, int64_t a_row, int64_t a_col, const T* B,
                          int64_t ldb, T* C, int64_t ldc) {
  detail::tile_gemm_impl<T, true>(M, N, K, A, a_row, a_col, B, ldb, C, ldc);
}

}  // namespace tddm::ag
