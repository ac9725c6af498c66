#include "infer/sampler.h"

#include <algorithm>
#include <cmath>

#include "autograd/ops.h"
#include "infer/solver.h"
#include "util/error.h"
#include "util/rng.h"

namespace tddm::infer {

namespace ag = tddm::ag;

SamplerNoise SamplerNoise::draw(uint64_t seed, int paths, int64_t anchors, int64_t points) {
  SamplerNoise n;
  Rng rng(seed);
  for (int p = 0; p < paths; ++p) {
    std::vector<float> e(size_t(anchors * points * 4));
    for (float& v : e) v = float(rng.normal());
    n.eps.push_back(std::move(e));
  }
  return n;
}

Sampler::Sampler(const nn::TddmModel& model, std::vector<float> anchors, SamplerOptions opt)
    : model_(model), anchors_(std::move(anchors)), opt_(std::move(opt)) {
  const auto& c = model_.config();
  TDDM_CHECK(int64_t(anchors_.size()) == int64_t(c.decoder.anchors) * c.future * 4, "sampler: ",
             anchors_.size() / size_t(c.future * 4), " anchors for a model with decoder.anchors = ", c.decoder.anchors);
}

int Sampler::paths() const {
  const int G = model_.config().decoder.groups;
  return opt_.asymmetric_cfg && G >= 2 && G % 2 == 0 ? 2 : 1;
}

namespace {
constexpr int kUncond = 0, kCond = 1;
}

SampleTrace Sampler::sample(nn::Context& ctx, const nn::Encoded& enc, const nn::Decoder::Cache& cache,
                            const SamplerNoise& noise, const std::vector<int>* forced_kept) const {
  const auto& cfg = model_.config();
  TDDM_CHECK(enc.batch() == 1, "sampler: plans one scene at a time, got a batch of ", enc.batch());
  const int P = paths(), G = cfg.decoder.groups, N = cfg.decoder.segments, L = cfg.segment_len();
  const int64_t M = cfg.decoder.anchors, T = cfg.future, W = T * 4, S = L + 1;
  TDDM_CHECK(int(noise.eps.size()) >= P, "sampler: noise for ", noise.eps.size(), " paths, ", P, " needed");
  const std::vector<double> grid = logsnr_grid(sched_, opt_.t_max, opt_.t_min, opt_.steps);
  // Far-term points (groups G/2 ... G - 1) of the conditional path are held, not advanced.
  std::vector<char> far(static_cast<size_t>(T), 0);
  for (int64_t p = 0; p < T; ++p) far[p] = P == 2 && ((p / L) / (N / G)) >= G / 2;
  const double a0 = sched_.alpha(grid[0]), s0 = sched_.sigma(grid[0]);
  const double af = sched_.alpha(opt_.t_far), sf = sched_.sigma(opt_.t_far);
  // States per path: [rows, 80, 4], rows = M until the first pruning, then 1.
  std::vector<std::vector<float>> x(static_cast<size_t>(P));
  for (int path = 0; path < P; ++path) {
    x[path].resize(size_t(M * W));
    for (int64_t m = 0; m < M; ++m)
      for (int64_t k = 0; k < W; ++k) {
        const bool held = path == kCond && far[k / 4];
        const size_t i = size_t(m * W + k);
        x[path][i] = float((held ? af : a0) * anchors_[i] + (held ? sf : s0) * noise.eps[path][i]);
      }
  }
  const std::vector<std::vector<float>> held = x;  // the held far-term values (kept rows gathered below)
  std::vector<std::vector<float>> held_kept(static_cast<size_t>(P)), prev(static_cast<size_t>(P)), last_x0(static_cast<size_t>(P));
  std::vector<std::vector<float>> last_dir(static_cast<size_t>(P));
  std::vector<std::vector<int64_t>> row_anchor(static_cast<size_t>(P));  // per path: the anchor of each kept row
  SampleTrace trace;
  trace.paths = P;
  trace.kept_anchor.assign(size_t(P), 0);
  int64_t rows = M;
  for (int i = 0; i < opt_.steps; ++i) {
    // One batched call for both paths: [1, P rows, 80, 4], a timestep per row and group.
    SamplerCall call;
    call.t = grid[i];
    for (int path = 0; path < P; ++path) call.x.insert(call.x.end(), x[path].begin(), x[path].end());
    for (int path = 0; path < P; ++path)
      for (int64_t r = 0; r < rows; ++r)
        for (int g = 0; g < G; ++g) call.t_in.push_back(float(path == kCond && g >= G / 2 ? opt_.t_far : grid[i]));
    // (The tape keeps the encoder tokens and cross-attention keys: nothing is reset between calls.)
    nn::DecoderOutput out = model_.decode(ctx, enc, cache, ctx.tape.constant_copy(call.x.data(), ag::Shape{1, P * rows, T, 4}),
                                          call.t_in);
    // Clean plans: each segment's points without its overlap point.
    const float* tr = out.traj.value().data();
    call.x0.resize(size_t(P * rows * W));
    for (int64_t r = 0; r < P * rows; ++r)
      for (int n = 0; n < N; ++n)
        for (int j = 1; j < S; ++j)
          std::copy(tr + ((r * N + n) * S + j) * 4, tr + ((r * N + n) * S + j + 1) * 4, &call.x0[size_t((r * T + n * L + j - 1) * 4)]);
    call.logits.assign(out.logits.value().begin(), out.logits.value().end());
    // Pruning: each path keeps its top-scored row (or both the best by their mean score).
    for (int path = 0; path < P; ++path) {
      const float* lg = &call.logits[size_t(path * rows)];
      int best = int(std::max_element(lg, lg + rows) - lg);
      if (opt_.shared_anchor && P == 2) {
        double top = -1e300;
        for (int64_t r = 0; r < rows; ++r) {
          const double mean = 0.5 * (call.logits[size_t(r)] + call.logits[size_t(rows + r)]);
          if (mean > top) top = mean, best = int(r);
        }
      }
      if (forced_kept && i == 0) best = (*forced_kept)[path];
      call.kept.push_back(best);
      if (i == 0) trace.kept_anchor[path] = best;
    }
    // The rows that go on: after the first call each path's top-scored anchor (keep = 1), or the
    // `keep` anchors best scored on the last path (the conditional one), the same for both paths so
    // that the fusion is per anchor (tddm-hybrid); later calls keep every row.
    if (i == 0) {
      for (int path = 0; path < P; ++path) row_anchor[path] = {int64_t(call.kept[path])};
      if (opt_.keep != 1) {
        const int64_t K = opt_.keep == 0 ? rows : std::min<int64_t>(opt_.keep, rows);
        const float* lg = &call.logits[size_t((P - 1) * rows)];
        std::vector<int64_t> order(static_cast<size_t>(rows));
        for (int64_t r = 0; r < rows; ++r) order[size_t(r)] = r;
        std::stable_sort(order.begin(), order.end(), [lg](int64_t a, int64_t b) { return lg[a] > lg[b]; });
        order.resize(size_t(K));
        for (int path = 0; path < P; ++path) row_anchor[path] = order;
        trace.row_anchor.assign(order.begin(), order.end());
      }
    }
    const int64_t kept_rows = i == 0 ? int64_t(row_anchor[0].size()) : rows;
    std::vector<std::vector<float>> x0(static_cast<size_t>(P));
    for (int path = 0; path < P; ++path) {
      // Rows `first + list[j]` of v, in that order (every row after the first call).
      auto gather = [&](const std::vector<float>& v, int64_t first) {
        std::vector<float> out;
        out.reserve(size_t(kept_rows * W));
        for (int64_t j = 0; j < kept_rows; ++j) {
          const int64_t r = first + (i == 0 ? row_anchor[path][size_t(j)] : j);
          out.insert(out.end(), v.begin() + r * W, v.begin() + (r + 1) * W);
        }
        return out;
      };
      x0[path] = gather(call.x0, path * rows);
      x[path] = gather(x[path], 0);
      if (i == 0) held_kept[path] = gather(held[path], 0);
    }
    const int64_t size = kept_rows * W;
    if (opt_.fuse_every_step && P == 2)
      for (int64_t k = 0; k < size; ++k) {
        const float u = x0[kUncond][k], c = x0[kCond][k];
        x0[kUncond][k] = x0[kCond][k] = float(u + opt_.cfg_scale * (c - u));
      }
    for (int path = 0; path < P; ++path) {
      const std::vector<float> dir = solver_direction(sched_, grid, i, x0[path], prev[path].empty() ? nullptr : &prev[path], opt_.order);
      solver_update(sched_, grid, i, x[path], dir);
      last_dir[path] = dir;
      if (path == kCond)  // only the near-term groups move
        for (int64_t k = 0; k < size; ++k)
          if (far[(k % W) / 4]) x[path][k] = held_kept[path][k];
      prev[path] = x0[path];
      last_x0[path] = x0[path];
    }
    rows = kept_rows;
    trace.calls.push_back(std::move(call));
  }
  // Each path's final trajectory (one per kept row): its last data estimate or its state at t_min (the
  // conditional path's far part from its last prediction, or the held anchor: clean when denoised);
  // then the fusion over all groups.
  const bool denoised = opt_.final == "denoised";
  trace.rows = int(rows);
  const int64_t size = rows * W;
  for (int path = 0; path < P; ++path) {
    std::vector<float> f = denoised ? last_dir[path] : x[path];
    if (path == kCond)
      for (int64_t k = 0; k < size; ++k) {
        if (!far[(k % W) / 4]) continue;
        const int64_t anchor = opt_.keep == 1 ? trace.kept_anchor[path] : trace.row_anchor[size_t(k / W)];
        if (opt_.far_term == "prediction") f[k] = last_x0[path][k];
        else f[k] = denoised ? anchors_[size_t(anchor * W + k % W)] : held_kept[path][k];
      }
    trace.path_traj.push_back(std::move(f));
  }
  trace.final_traj = trace.path_traj[kUncond];
  if (P == 2)
    for (int64_t k = 0; k < size; ++k) {
      const float u = trace.path_traj[kUncond][k], c = trace.path_traj[kCond][k];
      trace.final_traj[k] = float(u + opt_.cfg_scale * (c - u));
    }
  return trace;
}

}  // namespace tddm::infer
