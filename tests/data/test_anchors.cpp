// k-means anchors: recovery of separated clusters, determinism across thread counts, save/load.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include <hdf5.h>

#include "data/anchors.h"
#include "util/error.h"
#include "util/h5.h"
#include "util/rng.h"
#include "tests/error_of.h"

using namespace tddm;
using namespace tddm::data;

namespace {
// n points around each of `centres` (dim 2) with noise sigma.
std::vector<float> blobs(const std::vector<std::pair<float, float>>& centres, int n, double sigma, uint64_t seed) {
  Rng rng(seed);
  std::vector<float> x;
  for (int i = 0; i < n; ++i)
    for (auto [cx, cy] : centres) x.push_back(float(cx + rng.normal(0, sigma))), x.push_back(float(cy + rng.normal(0, sigma)));
  return x;
}
}  // namespace

TEST(KMeans, RecoversSeparatedClusters) {
  const std::vector<std::pair<float, float>> c = {{0, 0}, {10, 0}, {0, 10}, {10, 10}};
  const auto x = blobs(c, 200, 0.5, 1);
  KMeansOptions o;
  o.k = 4;
  o.seed = 3;
  const KMeansResult r = kmeans(x, 800, 2, o);
  for (auto [cx, cy] : c) {
    double best = 1e9;
    for (int j = 0; j < 4; ++j) best = std::min(best, double(std::hypot(r.centers[2 * j] - cx, r.centers[2 * j + 1] - cy)));
    EXPECT_LT(best, 0.2) << "centre (" << cx << ", " << cy << ") not found";
  }
  for (auto s : r.sizes) EXPECT_EQ(s, 200);
  // Inertia = sum of squared distances: about n * 2 * sigma^2.
  EXPECT_NEAR(r.inertia / 800.0, 2 * 0.25, 0.1);
}

TEST(KMeans, SameResultWithOneAndTwoThreads) {
  const auto x = blobs({{0, 0}, {3, 1}, {1, 4}, {5, 5}, {-2, 3}}, 500, 1.0, 2);
  KMeansOptions o;
  o.k = 7;
  o.seed = 11;
  omp_set_num_threads(1);
  const KMeansResult a = kmeans(x, 2500, 2, o);
  omp_set_num_threads(2);
  const KMeansResult b = kmeans(x, 2500, 2, o);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.sizes, b.sizes);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(KMeans, MoreClustersThanDistinctPointsReseedsEmptyOnes) {
  // 3 distinct locations, k = 5: clusters must still all be non-empty (duplicates split off).
  std::vector<float> x;
  for (int i = 0; i < 30; ++i) x.insert(x.end(), {float(i % 3) * 5.0f + 0.01f * float(i), 0.0f});
  KMeansOptions o;
  o.k = 5;
  const KMeansResult r = kmeans(x, 30, 2, o);
  for (auto s : r.sizes) EXPECT_GT(s, 0);
  EXPECT_THROW(kmeans(x, 30, 2, KMeansOptions{40}), Error);
  // A negative iteration count used to pass and return the k-means++ seeds as if converged.
  KMeansOptions none;
  none.k = 3, none.max_iter = -5;
  try {
    kmeans(x, 30, 2, none);
    FAIL() << "max_iter -5 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--max-iter must be >= 1, got -5"), std::string::npos) << e.what();
  }
}

TEST(Anchors, SaveLoadAndNormalizeRoundTrip) {
  Anchors a;
  a.k = 2;
  for (int j = 0; j < 2; ++j)
    for (int t = 0; t < 80; ++t) {
      const double h = 0.01 * t * (j ? -1 : 1);
      a.metres.insert(a.metres.end(), {float(0.5 * (t + 1)), float(j * 0.02 * t), float(std::cos(h)), float(std::sin(h))});
    }
  a.sizes = {3, 4};
  a.inertia = 1.5;
  a.stats_source = "test";
  const auto path = (std::filesystem::temp_directory_path() / "tddm_anchors_test.h5").string();
  a.save(path);
  const Anchors b = Anchors::load(path);
  EXPECT_EQ(b.metres, a.metres);
  EXPECT_EQ(b.sizes, a.sizes);
  const NormStats st = NormStats::diffusion_planner();
  const auto n = b.normalized(st);
  // x normalized by (x - 10) / 20, y by / 20, cos/sin kept.
  EXPECT_NEAR(n[0], (0.5 - 10) / 20, 1e-6);
  EXPECT_NEAR(n[4 * 80 + 4 * 10 + 1], 0.02 * 10 / 20, 1e-6);
  EXPECT_NEAR(n[2], 1.0, 1e-6);
}

namespace {

// A file whose dataset declares `dims` but stores nothing (chunked, never written): what a corrupt or
// hostile header looks like to a reader, at no disk cost.
std::string file_declaring(const std::string& name, const std::vector<hsize_t>& dims) {
  const auto path = (std::filesystem::temp_directory_path() / ("tddm_declared_" + name + ".h5")).string();
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  std::vector<hsize_t> chunk(dims.size(), 1);
  H5Pset_chunk(dcpl, int(chunk.size()), chunk.data());
  H5Dclose(H5Dcreate2(f, name.c_str(), H5T_NATIVE_FLOAT, space, H5P_DEFAULT, dcpl, H5P_DEFAULT));
  H5Pclose(dcpl), H5Sclose(space), H5Fclose(f);
  return path;
}

}  // namespace

TEST(Anchors, FileDeclaringMillionsOfAnchorsIsRefusedBeforeReading) {
  // Issue 20: 10^7 anchors ended in std::bad_alloc.
  const std::string path = file_declaring("anchors", {10000000, 80, 4});
  const std::string e = test::error_of([&] { Anchors::load(path); });
  EXPECT_NE(e.find(path + ": dataset 'anchors' holds 10000000 anchors, outside [1, 4096]"), std::string::npos) << e;
}

TEST(H5Read, ShapeBeyondMemoryIsANamedError) {
  // Any whole-dataset read: the declared size is checked against this machine's memory first.
  const std::string path = file_declaring("values", {1000000, 1000000});
  h5::File f = h5::File::open_read(path);
  const std::string e = test::error_of([&] { h5::read<float>(f.root(), "values"); });
  EXPECT_NE(e.find("'values': declares shape [1000000, 1000000] (4000 GB), more than this machine's"), std::string::npos) << e;
}

TEST(H5Strings, WrittenFixedLengthAndReadBackEitherWay) {
  // Issue 20: variable-length strings live in HDF5's global heap, whose reader crashed on a
  // bit-flipped file; ours are written fixed-length, and files with variable-length strings still read.
  const auto path = (std::filesystem::temp_directory_path() / "tddm_strings_test.h5").string();
  const std::vector<std::string> values = {"nuscenes-scene-0061", "", "stra\xc3\x9f" "e", "x"};
  {
    h5::File f = h5::File::create(path);
    h5::write_strings(f.root(), "fixed", values);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    const hsize_t n = values.size();
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t ds = H5Dcreate2(f.root().id(), "variable", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<const char*> ptrs;
    for (const auto& v : values) ptrs.push_back(v.c_str());
    H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data());
    H5Dclose(ds), H5Sclose(space), H5Tclose(type);
  }
  h5::File f = h5::File::open_read(path);
  EXPECT_EQ(h5::read_strings(f.root(), "fixed"), values);
  EXPECT_EQ(h5::read_strings(f.root(), "variable"), values);
  const hid_t ds = H5Dopen2(f.root().id(), "fixed", H5P_DEFAULT);
  const hid_t type = H5Dget_type(ds);
  EXPECT_EQ(H5Tis_variable_str(type), 0);
  EXPECT_EQ(H5Tget_size(type), values[0].size());
  H5Tclose(type), H5Dclose(ds);
}

TEST(H5Image, ARegisteredImageIsReadWithoutTheFileSystemAndCorruptOnesAreNamed) {
  // The fuzzers hand their inputs to the readers as in-memory images under a path that does not exist.
  const auto path = (std::filesystem::temp_directory_path() / "tddm_image_test.h5").string();
  {
    h5::File f = h5::File::create(path);
    h5::write(f.root(), "values", std::vector<float>{1, 2, 3}, {3});
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(path);
  const std::string image = "/nonexistent/image.h5";
  h5::register_file_image(image, bytes);
  {
    h5::File f = h5::File::open_read(image);
    EXPECT_EQ(h5::read<float>(f.root(), "values"), (std::vector<float>{1, 2, 3}));
  }
  h5::register_file_image(image, std::vector<uint8_t>(bytes.begin(), bytes.begin() + 100));  // truncated
  EXPECT_NE(test::error_of([&] { h5::File::open_read(image); }).find(image), std::string::npos);
  h5::unregister_file_image(image);
  EXPECT_NE(test::error_of([&] { h5::File::open_read(image); }).find("cannot open"), std::string::npos);
}
