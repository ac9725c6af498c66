// autograd/gemm.h: every transpose combination against a plain triple loop, at shapes that take
// every tiling path (several row tiles, the narrow column tiles of a weight gradient, ragged edges),
// and the same bits whatever the thread count, also with two callers at once.
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>
#include <vector>

#include "autograd/gemm.h"
#include "util/rng.h"

namespace tddm::ag {
namespace {

struct Case {
  int64_t m, n, k;
};

std::vector<double> random_values(size_t n, uint64_t seed) {
  Rng rng(seed);
  std::vector<double> v(n);
  for (double& x : v) x = rng.uniform(-1, 1);
  return v;
}

// C = beta C + op(A) op(B) the slow way, A stored [m, k] or [k, m], B stored [k, n] or [n, k].
std::vector<double> reference(bool ta, bool tb, const Case& c, const std::vector<double>& A, const std::vector<double>& B,
                              double beta, std::vector<double> C) {
  for (int64_t i = 0; i < c.m; ++i)
    for (int64_t j = 0; j < c.n; ++j) {
      double s = 0;
      for (int64_t p = 0; p < c.k; ++p) s += (ta ? A[p * c.m + i] : A[i * c.k + p]) * (tb ? B[j * c.k + p] : B[p * c.n + j]);
      C[i * c.n + j] = beta * C[i * c.n + j] + s;
    }
  return C;
}

// {96, 96, 300}: the tiles' k blocks of a transposed A; {64, 32, 520}: k blocks of any A; {40, 768, 20}:
// tiles beyond n = 384 (beside Eigen).
const Case kCases[] = {{1, 1, 1},     {7, 5, 3},     {96, 96, 300}, {300, 97, 40}, {129, 200, 17},
                       {600, 48, 96}, {64, 32, 520}, {40, 768, 20}, {5, 3, 0}};

TEST(Gemm, MatchesTheTripleLoopForEveryTransposeAndBeta) {
  for (const Case& c : kCases)
    for (int ta = 0; ta < 2; ++ta)
      for (int tb = 0; tb < 2; ++tb)
        for (double beta : {0.0, 1.0}) {
          const auto A = random_values(size_t(c.m * c.k), 1), B = random_values(size_t(c.k * c.n), 2);
          auto C = random_values(size_t(c.m * c.n), 3);
          const auto want = reference(ta, tb, c, A, B, beta, C);
          gemm<double>(ta, tb, c.m, c.n, c.k, A.data(), B.data(), beta, C.data());
          for (size_t i = 0; i < C.size(); ++i)
            ASSERT_NEAR(C[i], want[i], 1e-11) << c.m << "x" << c.n << "x" << c.k << " ta " << ta << " tb " << tb << " beta " << beta;
        }
}

// The product in float at `threads` threads, and (with two callers) the same product computed by
// two OpenMP threads at once, each into its own output.
std::vector<float> product(const Case& c, int threads, bool two_callers) {
  const auto Ad = random_values(size_t(c.m * c.k), 4), Bd = random_values(size_t(c.k * c.n), 5);
  const std::vector<float> A(Ad.begin(), Ad.end()), B(Bd.begin(), Bd.end());
  std::vector<float> C(size_t(c.m * c.n)), C2(C.size());
  const int restore = omp_get_max_threads();
  omp_set_num_threads(threads);
  if (two_callers) {
#pragma omp parallel num_threads(2)
    {
      for (int rep = 0; rep < 20; ++rep)
        gemm<float>(false, true, c.m, c.n, c.k, A.data(), B.data(), 0.0f, omp_get_thread_num() == 0 ? C.data() : C2.data());
    }
    EXPECT_EQ(0, std::memcmp(C.data(), C2.data(), C.size() * sizeof(float)));
  } else {
    gemm<float>(false, true, c.m, c.n, c.k, A.data(), B.data(), 0.0f, C.data());
  }
  omp_set_num_threads(restore);
  return C;
}

TEST(Gemm, SameBitsWhateverTheThreadCountAndWithTwoCallersAtOnce) {
  for (const Case& c : {Case{2240, 96, 96}, Case{96, 96, 2240}, Case{600, 384, 96}}) {
    const auto one = product(c, 1, false);
    EXPECT_EQ(one, product(c, 2, false)) << c.m << "x" << c.n << "x" << c.k;
    EXPECT_EQ(one, product(c, 3, false)) << c.m << "x" << c.n << "x" << c.k;
    EXPECT_EQ(one, product(c, 2, true)) << c.m << "x" << c.n << "x" << c.k;
  }
}

TEST(Gemm, NamesItsBackend) {
  const std::string name = gemm_backend();
  EXPECT_TRUE(name.rfind("OpenBLAS", 0) == 0 || name.rfind("eigen", 0) == 0) << name;
}

// OpenBLAS is used only where its kernels for the CPU are as wide as the build's vectors: an AVX-512
// build runs Eigen beside OpenBLAS's Haswell or Zen (AVX2) kernels, and OpenBLAS beside SkylakeX's.
TEST(Gemm, BlasIsChosenOnlyWhereItsKernelsAreAsWideAsTheBuild) {
#ifdef __AVX512F__
  EXPECT_FALSE(blas_kernels_as_wide_as_build("Haswell"));
  EXPECT_FALSE(blas_kernels_as_wide_as_build("Zen"));
  EXPECT_TRUE(blas_kernels_as_wide_as_build("SkylakeX"));
  EXPECT_TRUE(blas_kernels_as_wide_as_build("cooperlake"));
#else
  EXPECT_TRUE(blas_kernels_as_wide_as_build("Haswell"));
  EXPECT_TRUE(blas_kernels_as_wide_as_build("Zen"));
#endif
}

}  // namespace
}  // namespace tddm::ag

