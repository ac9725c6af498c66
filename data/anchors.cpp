#include "data/anchors.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

#include "autograd/kernels.h"
#include "autograd/ops.h"
#include "data/scene_dataset.h"
#include "util/error.h"
#include "util/files.h"
#include "util/h5.h"
#include "util/rng.h"

namespace tddm::data {

namespace {

using ag::Shape;
using ag::Tape;

// Squared distances [n, k] = |x|^2 + |c|^2 - 2 x c^T, the cross term one matmul on the engine.
void distances(Tape<float>& tape, const float* x, const std::vector<float>& x_norm2, int64_t n, int64_t dim,
               const std::vector<float>& centers, int64_t k, std::vector<float>& out) {
  tape.reset();
  ag::NoGradGuard<float> guard(tape);
  auto X = tape.constant(ag::Tensor<float>(const_cast<float*>(x), Shape{n, dim}));
  auto C = tape.constant(ag::Tensor<float>(const_cast<float*>(centers.data()), Shape{k, dim}));
  const float* xc = ag::matmul(X, C, true).value().data();  // [n, k]
  std::vector<float> c_norm2(size_t(k), 0.0f);
  for (int64_t j = 0; j < k; ++j)
    for (int64_t d = 0; d < dim; ++d) c_norm2[j] += centers[j * dim + d] * centers[j * dim + d];
  out.resize(size_t(n * k));
  ag::parallel_for(n, k, [&](int64_t i) {
    for (int64_t j = 0; j < k; ++j) out[i * k + j] = std::max(0.0f, x_norm2[i] + c_norm2[j] - 2.0f * xc[i * k + j]);
  });
}

double squared(const float* a, const float* b, int64_t dim) {
  double s = 0;
  for (int64_t d = 0; d < dim; ++d) s += double(a[d] - b[d]) * double(a[d] - b[d]);
  return s;
}

// Index i with cumulative weight just above u * total (weights >= 0).
int64_t sample_weighted(const std::vector<double>& w, double u) {
  double total = 0;
  for (double v : w) total += v;
  double target = u * total, acc = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    acc += w[i];
    if (acc > target) return int64_t(i);
  }
  return int64_t(w.size()) - 1;
}

// Greedy k-means++: each new centre is the best of 2 + ln k candidates drawn proportionally to D^2.
std::vector<float> kmeanspp(const float* x, int64_t n, int64_t dim, int k, Rng& rng) {
  std::vector<float> centers;
  const int64_t first = int64_t(rng.below(uint64_t(n)));
  centers.insert(centers.end(), x + first * dim, x + (first + 1) * dim);
  std::vector<double> closest(static_cast<size_t>(n));
  ag::parallel_for(n, dim, [&](int64_t i) { closest[i] = squared(x + i * dim, x + first * dim, dim); });
  const int trials = 2 + int(std::log(double(k)));
  std::vector<double> cand_d(static_cast<size_t>(n)), best_d(static_cast<size_t>(n));
  for (int c = 1; c < k; ++c) {
    double best_pot = std::numeric_limits<double>::infinity();
    int64_t best = 0;
    for (int t = 0; t < trials; ++t) {
      const int64_t cand = sample_weighted(closest, rng.uniform());
      ag::parallel_for(n, dim, [&](int64_t i) { cand_d[i] = std::min(closest[i], squared(x + i * dim, x + cand * dim, dim)); });
      double pot = 0;
      for (double v : cand_d) pot += v;  // sequential: order fixed
      if (pot < best_pot) best_pot = pot, best = cand, best_d.swap(cand_d);
    }
    closest.swap(best_d);
    centers.insert(centers.end(), x + best * dim, x + (best + 1) * dim);
  }
  return centers;
}

}  // namespace

namespace {
// One k-means++ initialization followed by Lloyd iterations.
KMeansResult kmeans_once(const std::vector<float>& points, int64_t n, int64_t dim, const KMeansOptions& opt, uint64_t seed);
}  // namespace

KMeansResult kmeans(const std::vector<float>& points, int64_t n, int64_t dim, const KMeansOptions& opt) {
  TDDM_CHECK(opt.k >= 1 && opt.k <= kMaxAnchors, "kmeans: k must lie in [1, ", kMaxAnchors, "], got ", opt.k);
  TDDM_CHECK(n >= opt.k, "kmeans: ", n, " samples for k = ", opt.k, " clusters");
  TDDM_CHECK(int64_t(points.size()) == n * dim, "kmeans: ", points.size(), " values for ", n, " x ", dim);
  TDDM_CHECK(opt.n_init >= 1, "kmeans: n_init must be >= 1, got ", opt.n_init);
  TDDM_CHECK(opt.max_iter >= 1, "kmeans: --max-iter must be >= 1, got ", opt.max_iter);
  TDDM_CHECK(std::isfinite(opt.tol) && opt.tol >= 0, "kmeans: tol must be a finite number >= 0, got ", opt.tol);
  KMeansResult best;
  for (int r = 0; r < opt.n_init; ++r) {
    const uint64_t seed = opt.n_init == 1 ? opt.seed : Rng::derive(opt.seed, uint64_t(r)).next_u64();
    KMeansResult run = kmeans_once(points, n, dim, opt, seed);
    if (r == 0 || run.inertia < best.inertia) best = std::move(run);
  }
  return best;
}

namespace {

KMeansResult kmeans_once(const std::vector<float>& points, int64_t n, int64_t dim, const KMeansOptions& opt, uint64_t seed) {
  const int64_t k = opt.k;
  const float* x = points.data();
  Rng rng(seed);
  KMeansResult r;
  r.centers = kmeanspp(x, n, dim, opt.k, rng);
  // scikit-learn's tolerance: relative to the mean variance of the data.
  double mean_var = 0;
  for (int64_t d = 0; d < dim; ++d) {
    double s = 0, s2 = 0;
    for (int64_t i = 0; i < n; ++i) s += x[i * dim + d], s2 += double(x[i * dim + d]) * x[i * dim + d];
    mean_var += s2 / double(n) - (s / double(n)) * (s / double(n));
  }
  const double tol = opt.tol * mean_var / double(dim);
  std::vector<float> x_norm2(static_cast<size_t>(n));
  ag::parallel_for(n, dim, [&](int64_t i) {
    double s = 0;
    for (int64_t d = 0; d < dim; ++d) s += double(x[i * dim + d]) * x[i * dim + d];
    x_norm2[i] = float(s);
  });
  Tape<float> tape;
  std::vector<float> dist;
  r.labels.assign(size_t(n), 0);
  std::vector<double> best(static_cast<size_t>(n));
  for (r.iterations = 1; r.iterations <= opt.max_iter; ++r.iterations) {
    distances(tape, x, x_norm2, n, dim, r.centers, k, dist);
    ag::parallel_for(n, k, [&](int64_t i) {
      const float* row = &dist[i * k];
      r.labels[i] = int(std::min_element(row, row + k) - row);
    });
    // New centres: sums in fixed point order per chunk, chunks added in order.
    std::vector<double> sums(size_t(k * (dim + 1)), 0.0);
    ag::chunked_column_reduce<double>(n, k * (dim + 1), sums.data(), [&](int64_t i, double* acc) {
      double* c = acc + r.labels[i] * (dim + 1);
      for (int64_t d = 0; d < dim; ++d) c[d] += x[i * dim + d];
      c[dim] += 1;
    });
    // Exact squared distance of each point to its centre (for re-seeding and inertia).
    ag::parallel_for(n, dim, [&](int64_t i) { best[i] = squared(x + i * dim, &r.centers[r.labels[i] * dim], dim); });
    std::vector<float> next(r.centers.size());
    std::vector<char> taken(static_cast<size_t>(n), 0);
    for (int64_t j = 0; j < k; ++j) {
      const double count = sums[j * (dim + 1) + dim];
      if (count > 0) {
        for (int64_t d = 0; d < dim; ++d) next[j * dim + d] = float(sums[j * (dim + 1) + d] / count);
        continue;
      }
      // Empty cluster: the point farthest from its centre (not yet used) becomes its centre.
      int64_t far = -1;
      for (int64_t i = 0; i < n; ++i)
        if (!taken[i] && (far < 0 || best[i] > best[far])) far = i;
      taken[far] = 1;
      std::copy(x + far * dim, x + (far + 1) * dim, next.begin() + j * dim);
    }
    double shift = 0;
    for (size_t i = 0; i < next.size(); ++i) shift += double(next[i] - r.centers[i]) * (next[i] - r.centers[i]);
    r.centers.swap(next);
    if (shift <= tol) break;
  }
  r.iterations = std::min(r.iterations, opt.max_iter);
  // Final assignment and inertia against the final centres.
  distances(tape, x, x_norm2, n, dim, r.centers, k, dist);
  r.sizes.assign(size_t(k), 0);
  r.inertia = 0;
  for (int64_t i = 0; i < n; ++i) {
    const float* row = &dist[i * k];
    r.labels[i] = int(std::min_element(row, row + k) - row);
    ++r.sizes[r.labels[i]];
    r.inertia += squared(x + i * dim, &r.centers[r.labels[i] * dim], dim);
  }
  return r;
}

}  // namespace

std::vector<float> normalized_futures(const std::vector<std::string>& files, const NormStats& stats, int64_t& n) {
  size_t key = 0;
  const auto& keys = scene_keys();
  while (key < keys.size() && std::string(keys[key].name) != "ego_agent_future") ++key;
  std::vector<float> out;
  std::vector<float> traj(kFuture * 4);
  for (const auto& f : files) {
    SceneDataset ds(f);
    for (int64_t c = 0; c < ds.num_chunks(); ++c) {
      auto chunk = ds.read_chunk(c);
      for (int64_t i = chunk->first; i < chunk->first + chunk->count; ++i) {
        stats.normalize_trajectory(chunk->floats(key, i), kFuture, traj.data());
        for (int t = 0; t < kFuture; ++t) out.push_back(traj[t * 4]), out.push_back(traj[t * 4 + 1]);
      }
    }
  }
  n = int64_t(out.size() / (2 * kFuture));
  return out;
}

Anchors build_anchors(const std::vector<std::string>& files, const NormStats& stats, const KMeansOptions& opt) {
  int64_t n = 0;
  const std::vector<float> x = normalized_futures(files, stats, n);
  TDDM_CHECK(n >= opt.k, files.empty() ? std::string("anchors") : files[0], ": ", n, " samples for k = ", opt.k);
  const KMeansResult r = kmeans(x, n, 2 * kFuture, opt);
  Anchors a;
  a.k = opt.k;
  a.sizes = r.sizes;
  a.inertia = r.inertia;
  a.iterations = r.iterations;
  a.num_samples = n;
  a.seed = opt.seed;
  a.stats_source = stats.source;
  // Back to metres through the trajectory rule (cos = 1, sin = 0 placeholders), then headings.
  std::vector<float> norm(kFuture * 4), xyh(kFuture * 3);
  for (int j = 0; j < opt.k; ++j) {
    for (int t = 0; t < kFuture; ++t) {
      norm[t * 4] = r.centers[j * 2 * kFuture + 2 * t];
      norm[t * 4 + 1] = r.centers[j * 2 * kFuture + 2 * t + 1];
      norm[t * 4 + 2] = 1, norm[t * 4 + 3] = 0;
    }
    stats.denormalize_trajectory(norm.data(), kFuture, xyh.data());
    double px = 0, py = 0, heading = 0;
    for (int t = 0; t < kFuture; ++t) {
      const double dx = xyh[t * 3] - px, dy = xyh[t * 3 + 1] - py;
      if (std::hypot(dx, dy) > 1e-3) heading = std::atan2(dy, dx);  // standing still: keep the last heading
      a.metres.insert(a.metres.end(), {xyh[t * 3], xyh[t * 3 + 1], float(std::cos(heading)), float(std::sin(heading))});
      px = xyh[t * 3], py = xyh[t * 3 + 1];
    }
  }
  return a;
}

std::vector<float> Anchors::normalized(const NormStats& stats) const {
  std::vector<float> out(metres.size()), xyh(kFuture * 3);
  for (int j = 0; j < k; ++j) {
    for (int t = 0; t < kFuture; ++t) {
      const float* m = &metres[(j * kFuture + t) * 4];
      xyh[t * 3] = m[0], xyh[t * 3 + 1] = m[1], xyh[t * 3 + 2] = std::atan2(m[3], m[2]);
    }
    stats.normalize_trajectory(xyh.data(), kFuture, &out[j * kFuture * 4]);
  }
  return out;
}

void Anchors::save(const std::string& path) const {
  AtomicPath out(path);
  {
    h5::File f = h5::File::create(out.temp());
    const h5::Location root = f.root();
    h5::write(root, "anchors", metres, {hsize_t(k), hsize_t(kFuture), 4});
    h5::write(root, "sizes", sizes, {hsize_t(k)});
    h5::set_attr(root, "format", std::string("tddm.anchors"));
    h5::set_attr(root, "k", int64_t(k));
    h5::set_attr(root, "seed", int64_t(seed));
    h5::set_attr(root, "inertia", inertia);
    h5::set_attr(root, "iterations", int64_t(iterations));
    h5::set_attr(root, "num_samples", num_samples);
    h5::set_attr(root, "stats_source", stats_source);
  }
  out.commit();
}

Anchors Anchors::load(const std::string& path) {
  h5::File f = h5::File::open_read(path);
  const h5::Location root = f.root();
  Anchors a;
  // The shape is checked before the read: a header declaring 10^7 anchors must not allocate them.
  const h5::Dims dims = h5::shape(root, "anchors");
  TDDM_CHECK(dims.size() == 3 && dims[1] == hsize_t(kFuture) && dims[2] == 4, path, ": dataset 'anchors' must be [K, ",
             kFuture, ", 4]");
  TDDM_CHECK(dims[0] >= 1 && dims[0] <= hsize_t(kMaxAnchors), path, ": dataset 'anchors' holds ", dims[0],
             " anchors, outside [1, ", kMaxAnchors, "]");
  a.metres = h5::read<float>(root, "anchors");
  a.k = int(dims[0]);
  // Its shape too, before the read (the anchors fuzzer: a 'sizes' of 1.6 G entries was read whole).
  h5::expect_shape(root, "sizes", {dims[0]});
  a.sizes = h5::read<int64_t>(root, "sizes");
  for (float v : a.metres) TDDM_CHECK(std::isfinite(v), path, ": dataset 'anchors' holds a non-finite value");
  a.inertia = h5::attr_double(root, "inertia");
  a.iterations = int(h5::attr_int(root, "iterations"));
  a.num_samples = h5::attr_int(root, "num_samples");
  a.seed = uint64_t(h5::attr_int(root, "seed"));
  a.stats_source = h5::attr_string(root, "stats_source");
  return a;
}

void draw_anchors(const Anchors& a, const std::string& path) {
  // Forward (x) points up, left (y) points left; 1 px = 0.5 m.
  double max_x = 10, max_y = 5;
  for (int i = 0; i < a.k * kFuture; ++i) max_x = std::max(max_x, double(std::abs(a.metres[i * 4]))), max_y = std::max(max_y, double(std::abs(a.metres[i * 4 + 1])));
  const double s = 4.0, w = 2 * max_y * s + 40, h = max_x * s + 40;
  int64_t biggest = 1;
  for (auto v : a.sizes) biggest = std::max(biggest, v);
  std::string svg = cat("<svg xmlns='http://www.w3.org/2000/svg' width='", int(w), "' height='", int(h),
                        "' style='background:#fff'><g fill='none' stroke-linecap='round'>\n");
  for (int j = 0; j < a.k; ++j) {
    std::string pts = cat(w / 2, ",", h - 20, " ");
    for (int t = 0; t < kFuture; ++t) {
      const float* m = &a.metres[(j * kFuture + t) * 4];
      pts += cat(w / 2 - m[1] * s, ",", h - 20 - m[0] * s, " ");
    }
    const double width = 0.5 + 3.5 * double(a.sizes[j]) / double(biggest);
    svg += cat("<polyline points='", pts, "' stroke='hsl(", (j * 360) / a.k, ",70%,45%)' stroke-width='", width, "'/>\n");
  }
  svg += cat("</g><text x='8' y='16' font-family='sans-serif' font-size='12'>", a.k, " anchors, ", a.num_samples,
             " samples, inertia ", a.inertia, "</text></svg>\n");
  write_text_atomic(path, svg);
}

}  // namespace tddm::data
