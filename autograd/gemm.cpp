#include "autograd/gemm.h"

#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

#include "autograd/kernels.h"
#include "autograd/tile_gemm.h"
#include "autograd/transpose.h"

#ifdef TDDM_WITH_OPENBLAS
#include <cblas.h>
#endif

namespace tddm::ag {

namespace {

// Tiles of C: about 128 rows; a matrix of fewer than 4 row tiles (a weight gradient [N, K] has few
// rows) is also cut into columns of about 48, so that both cores get work. Tiles of one matrix are
// equal in size (the last one at most a little smaller), so that two threads finish together.
constexpr int64_t kTileRows = 128, kTileColsNarrow = 48, kMinRowTiles = 4;

struct Tiling {
  int64_t rows, cols, row_tiles, col_tiles;
};

int64_t ceil_div(int64_t a, int64_t b) { return (a + b - 1) / b; }

Tiling tiling_for(int64_t m, int64_t n) {
  Tiling t{m, n, ceil_div(m, kTileRows), 1};
  t.rows = ceil_div(m, t.row_tiles);
  t.row_tiles = ceil_div(m, t.rows);
  if (t.row_tiles < kMinRowTiles && n > kTileColsNarrow) {
    t.cols = ceil_div(n, ceil_div(n, kTileColsNarrow));
    t.col_tiles = ceil_div(n, t.cols);
  }
  return t;
}

#ifdef TDDM_WITH_OPENBLAS
// OpenBLAS computes every call on the calling thread; our tiles are the parallelism.
void one_thread_per_call() {
  static const bool once = [] {
    openblas_set_num_threads(1);
    return true;
  }();
  (void)once;
}

// One single-threaded call on the tile C[r0:r0+mr, c0:c0+nc]: A's rows r0.. (columns when transposed), B's
// columns c0.. (rows when transposed); leading dimensions are the whole matrices'.
void blas_tile(bool ta, bool tb, int64_t m, int64_t n, int64_t k, const float* A, const float* B, float beta, float* C,
               int64_t r0, int64_t mr, int64_t c0, int64_t nc) {
  const float* a = ta ? A + r0 : A + r0 * k;
  const float* b = tb ? B + c0 * k : B + c0;
  cblas_sgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, int(mr), int(nc), int(k),
              1.0f, a, int(ta ? m : k), b, int(tb ? k : n), beta, C + r0 * n + c0, int(n));
}
void blas_tile(bool ta, bool tb, int64_t m, int64_t n, int64_t k, const double* A, const double* B, double beta,
               double* C, int64_t r0, int64_t mr, int64_t c0, int64_t nc) {
  const double* a = ta ? A + r0 : A + r0 * k;
  const double* b = tb ? B + c0 * k : B + c0;
  cblas_dgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, int(mr), int(nc), int(k),
              1.0, a, int(ta ? m : k), b, int(tb ? k : n), beta, C + r0 * n + c0, int(n));
}
#endif

// The same tile on Eigen (single-threaded: the build sets EIGEN_DONT_PARALLELIZE).
template <class T>
void eigen_tile(bool ta, bool tb, int64_t m, int64_t n, int64_t k, const T* A, const T* B, T beta, T* C, int64_t r0,
                int64_t mr, int64_t c0, int64_t nc) {
  using Strided = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
  Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>> Ct(
      C + r0 * n + c0, mr, nc, Eigen::OuterStride<>(n));
  auto product = [&](const auto& Ao, const auto& Bo) {
    if (beta == T(0)) Ct.noalias() = Ao * Bo;
    else if (beta == T(1)) Ct.noalias() += Ao * Bo;
    else Ct = beta * Ct + Ao * Bo;
  };
  auto with_b = [&](const auto& Ao) {
    if (tb) product(Ao, Strided(B + c0 * k, nc, k, Eigen::OuterStride<>(k)).transpose());
    else product(Ao, Strided(B + c0, k, nc, Eigen::OuterStride<>(n)));
  };
  if (ta) with_b(Strided(A + r0, k, mr, Eigen::OuterStride<>(m)).transpose());
  else with_b(Strided(A + r0 * k, mr, k, Eigen::OuterStride<>(k)));
}

enum class Kernel { kBlas, kEigen, kRegisterTiles };

// k per pass of the tiles when k is long or A is read transposed: a block's B rows (k x 2 vectors) and
// A's cache lines (k of them when A is transposed: each holds the band's 6 values) stay in L1D
// (16 + 8 KB at 128; 256 thrashed it: 0.53 of peak against 0.75, AVX-512, 48 KB L1D). A block's partial
// sums wait in C and the next block continues them, so every element's k-sum still runs in order.
constexpr int64_t kTileKBlock = 128, kTileWholeK = 384, kMinRowsToPackLargeB = 256;

// The register tiles of autograd/tile_gemm.h, for C = A B, A B^T and A^T B with beta 0 or 1 and whole
// vectors of C's columns in every tile. Beside OpenBLAS (AVX2 machines) they win at the small operands
// of the model's mixers and MLPs only (k and n up to 384, A not transposed: 1.2-1.9x OpenBLAS per tile
// at k, n = 24..96), and weight gradients (A^T B over the batch's rows) stay on the library. Beside
// Eigen (AVX-512 builds, blas_kernels_as_wide_as_build) they win at every linear shape of the model,
// with k cut into blocks (kTileKBlock) where it is long or A is read transposed: at one thread, a
// 2240x192x768 forward 1.35x, a 192x2240x192 weight gradient 1.4x Eigen (docs/performance.md).
template <class T>
bool register_tiles_win(bool blas, bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, T beta, const Tiling& t) {
  constexpr int64_t L = tile_lanes<T>();
  if (!(beta == T(0) || beta == T(1)) || n % L != 0 || t.cols % L != 0 || (trans_a && trans_b)) return false;
  const bool small_operands = !trans_a && k <= 384 && n <= 384;
  if (blas) return small_operands;
  // Beside Eigen, everything; but B^T is packed on the caller's thread before the tiles start, which
  // a few rows do not repay at large n or k (40x192x768 on 2 threads: 177 GFLOP/s against Eigen's 276).
  return small_operands || !trans_b || m >= kMinRowsToPackLargeB;
}

// B^T packed [k, n] for the register tiles (B is [n, k] when trans_b): one pass per call, before the
// tiles start, on the caller's thread.
template <class T>
const T* packed_b(bool trans_b, int64_t n, int64_t k, const T* B) {
  if (!trans_b) return B;
  thread_local std::vector<T> buf;
  if (buf.size() < size_t(n * k)) buf.resize(size_t(n * k));
  transpose_into<T, false>(B, k, n, k, buf.data(), n);
  return buf.data();
}

// The tiles of C in parallel, each on OpenBLAS (when built with it and asked for), on the register
// tiles where they win, or on Eigen.
template <class T>
void tiled_gemm(bool blas, bool register_tiles, bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const T* A,
                const T* B, T beta, T* C) {
  if (m == 0 || n == 0) return;
  if (k == 0) {  // an empty sum: C = beta C
    for (int64_t i = 0; i < m * n; ++i) C[i] = beta == T(0) ? T(0) : beta * C[i];
    return;
  }
  const Tiling t = tiling_for(m, n);
  Kernel kernel = blas ? Kernel::kBlas : Kernel::kEigen;
  if (register_tiles && register_tiles_win(blas, trans_a, trans_b, m, n, k, beta, t)) kernel = Kernel::kRegisterTiles;
#ifdef TDDM_WITH_OPENBLAS
  if (kernel == Kernel::kBlas) one_thread_per_call();
#endif
  const T* Bp = kernel == Kernel::kRegisterTiles ? packed_b(trans_b, n, k, B) : B;
  parallel_for(t.row_tiles * t.col_tiles, t.rows * t.cols * k * 2, [&](int64_t tile) {
    const int64_t r0 = (tile / t.col_tiles) * t.rows, c0 = (tile % t.col_tiles) * t.cols;
    const int64_t mr = std::min(t.rows, m - r0), nc = std::min(t.cols, n - c0);
    if (kernel == Kernel::kRegisterTiles) {
      // A(r, p) at A[r k + p], or A[p m + r] transposed.
      const T* a = trans_a ? A + r0 : A + r0 * k;
      const int64_t a_row = trans_a ? 1 : k, a_col = trans_a ? m : 1;
      const int64_t block = trans_a || k > kTileWholeK ? kTileKBlock : k;
      for (int64_t k0 = 0; k0 < k; k0 += block) {
        const int64_t kb = std::min(block, k - k0);
        T* c = C + r0 * n + c0;
        if (k0 == 0 && beta == T(0)) tile_gemm(mr, nc, kb, a + k0 * a_col, a_row, a_col, Bp + k0 * n + c0, n, c, n);
        else tile_gemm_acc(mr, nc, kb, a + k0 * a_col, a_row, a_col, Bp + k0 * n + c0, n, c, n);
      }
      return;
    }
#ifdef TDDM_WITH_OPENBLAS
    if (kernel == Kernel::kBlas) return blas_tile(trans_a, trans_b, m, n, k, A, B, beta, C, r0, mr, c0, nc);
#endif
    eigen_tile(trans_a, trans_b, m, n, k, A, B, beta, C, r0, mr, c0, nc);
  });
}

#ifdef __AVX512F__  // -march=native: what Eigen vectorizes with
constexpr bool kBuildIsAvx512 = true;
#else
constexpr bool kBuildIsAvx512 = false;
#endif

// OpenBLAS, when built with it and its kernels on this CPU are as wide as this build's vectors.
bool use_blas() {
#ifdef TDDM_WITH_OPENBLAS
  static const bool use = blas_kernels_as_wide_as_build(openblas_get_corename());
  return use;
#else
  return false;
#endif
}

}  // namespace

bool blas_kernels_as_wide_as_build(const std::string& corename) {
  if (!kBuildIsAvx512) return true;
  std::string core = corename;
  for (char& c : core) c = char(std::tolower(static_cast<unsigned char>(c)));
  for (const char* wide : {"skylakex", "cooperlake", "sapphirerapids"})
    if (core.find(wide) != std::string::npos) return true;
  return false;
}

template <class T>
void gemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const T* A, const T* B, T beta, T* C) {
  tiled_gemm(use_blas(), true, trans_a, trans_b, m, n, k, A, B, beta, C);
}

template <class T>
void gemm_eigen(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const T* A, const T* B, T beta, T* C) {
  tiled_gemm(false, false, trans_a, trans_b, m, n, k, A, B, beta, C);
}

const char* gemm_backend() {
  static const std::string name = [] {
    const std::string eigen = "eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
                              std::to_string(EIGEN_MAJOR_VERSION) + "." + std::to_string(EIGEN_MINOR_VERSION);
    std::string label = eigen;
#ifdef TDDM_WITH_OPENBLAS
    // "OpenBLAS 0.3.21 NO_LAPACKE DYNAMIC_ARCH ...": its first two words.
    const std::string config = openblas_get_config();
    const std::string blas = config.substr(0, config.find(' ', config.find(' ') + 1));
    label = use_blas() ? blas + ", one thread per tile"
                       : eigen + " (" + blas + "'s " + openblas_get_corename() + " kernels are narrower than this AVX-512 build)";
#endif
    return label + (use_blas() ? "; register tiles for k, n <= 384" : "; register tiles where n is whole vectors");
  }();
  return name.c_str();
}

template void gemm(bool, bool, int64_t, int64_t, int64_t, const float*, const float*, float, float*);
template void gemm(bool, bool, int64_t, int64_t, int64_t, const double*, const double*, double, double*);
template void gemm_eigen(bool, bool, int64_t, int64_t, int64_t, const float*, const float*, float, float*);
template void gemm_eigen(bool, bool, int64_t, int64_t, int64_t, const double*, const double*, double, double*);

}  // namespace tddm::ag
