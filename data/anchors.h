// Trajectory anchors: k-means over the normalized 80-point ego futures (x, y), the distance matrix a
// matmul on the engine's tensors; greedy k-means++ seeding (2 + ln k candidates per centre, as
// scikit-learn does), Lloyd iterations, empty clusters re-seeded with the farthest points; the best of
// n_init restarts. Deterministic for a seed whatever the thread count (assignments are per point, sums
// reduced in fixed chunks).
//
// anchors.h5: "anchors" [K, 80, 4] float32 in metres (x, y, cos h, sin h; headings from consecutive
// differences, the first from the origin), "sizes" [K] int64; attributes k, seed, inertia (normalized
// units, as k-means minimized it), iterations, num_samples, stats_source.
#pragma once
#include <string>
#include <vector>

#include "data/stats.h"

namespace tddm::data {

// The most anchors a model or an anchors file may hold (the model config's bound on decoder.anchors).
inline constexpr int kMaxAnchors = 4096;

struct KMeansOptions {
  int k = 20;
  uint64_t seed = 0;
  int n_init = 4;  // k-means++ restarts (init r seeded by Rng::derive(seed, r)); the lowest inertia wins
  int max_iter = 300;
  double tol = 1e-4;  // stop when centres move less than tol * mean per-dimension variance (scikit-learn's rule)
};

struct KMeansResult {
  std::vector<float> centers;  // [k, dim]
  std::vector<int64_t> sizes;  // [k]
  std::vector<int> labels;     // [n]
  double inertia = 0;          // sum of squared distances to the nearest centre
  int iterations = 0;
};

// points [n, dim] row-major.
KMeansResult kmeans(const std::vector<float>& points, int64_t n, int64_t dim, const KMeansOptions& opt);

struct Anchors {
  int k = 0;
  std::vector<float> metres;  // [k, 80, 4]: x, y, cos h, sin h
  std::vector<int64_t> sizes;
  double inertia = 0;
  int iterations = 0;
  int64_t num_samples = 0;
  uint64_t seed = 0;
  std::string stats_source;

  void save(const std::string& path) const;  // atomic
  static Anchors load(const std::string& path);
  // [k, 80, 4] normalized by TDDM's trajectory rule (the model's input).
  std::vector<float> normalized(const NormStats& stats) const;
};

// The normalized (x, y) futures of every sample of the files: [n, 160].
std::vector<float> normalized_futures(const std::vector<std::string>& files, const NormStats& stats, int64_t& n);
// k-means anchors of those futures.
Anchors build_anchors(const std::vector<std::string>& files, const NormStats& stats, const KMeansOptions& opt);
// An SVG of the anchors in metres (ego at the origin, x up), line width by cluster size.
void draw_anchors(const Anchors& a, const std::string& path);

}  // namespace tddm::data
