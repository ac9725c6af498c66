// Validation: the objective's loss terms at random timesteps (fixed noise), anchor classification
// accuracy, and ADE / FDE of one model call at t_max (top-scored anchor, and min over anchors).

#include <cmath>

#include "autograd/ops.h"
#include "util/parallel.h"
#include "train/trainer.h"

namespace tddm::train {

namespace ag = tddm::ag;

namespace {

// The plan of each anchor: each segment's points without its overlap point, de-normalized to metres.
// traj [B, M, N (L + 1), 4] -> [B, M, 80, 3] (x, y, heading).
std::vector<float> plans_in_metres(const ag::Tensor<float>& traj, int64_t N, int64_t L, const data::NormStats& stats) {
  const int64_t B = traj.dim(0), M = traj.dim(1), S = L + 1, P = N * L;
  std::vector<float> norm(size_t(P * 4)), out(size_t(B * M * P * 3));
  for (int64_t bm = 0; bm < B * M; ++bm) {
    const float* src = traj.data() + bm * N * S * 4;
    for (int64_t n = 0; n < N; ++n)
      for (int64_t j = 1; j < S; ++j) std::copy(src + (n * S + j) * 4, src + (n * S + j + 1) * 4, &norm[(n * L + j - 1) * 4]);
    stats.denormalize_trajectory(norm.data(), size_t(P), &out[size_t(bm * P * 3)]);
  }
  return out;
}

// ADE and FDE (metres, x and y) of one plan [80, 3] against the ground truth [80, 3].
std::pair<double, double> displacement(const float* plan, const float* gt, int64_t P) {
  double ade = 0;
  for (int64_t p = 0; p < P; ++p) ade += std::hypot(plan[p * 3] - gt[p * 3], plan[p * 3 + 1] - gt[p * 3 + 1]);
  const int64_t e = P - 1;
  return {ade / double(P), std::hypot(plan[e * 3] - gt[e * 3], plan[e * 3 + 1] - gt[e * 3 + 1])};
}

}  // namespace

ValMetrics validate(nn::TddmModel& model, const Objective& objective, const data::NormStats& stats,
                    const std::vector<data::SceneBatch>& batches, uint64_t seed, double t_max) {
  const auto& cfg = model.config();
  const int64_t M = cfg.decoder.anchors, N = cfg.decoder.segments, L = cfg.segment_len(), P = N * L;
  // Batches in parallel, each on its own tape with single-threaded kernels; summed in batch order.
  std::vector<ValMetrics> per(batches.size());
  auto one = [&](int64_t bi) {
    const data::SceneBatch& b = batches[bi];
    const int64_t B = b.size;
    ValMetrics& v = per[bi];
    ag::Tape<float> tape;
    ag::NoGradGuard<float> guard(tape);
    nn::Context ctx{tape, model.params()};
    nn::Encoded enc = model.encode(ctx, nn::scene_inputs(b));
    nn::Decoder::Cache cache = model.precompute(ctx, enc);
    // (1) the training objective at random timesteps, noise fixed by (seed, batch).
    Rng rng = Rng::derive(seed, uint64_t(bi));
    NoisedInputs in = objective.noise(b, rng);
    nn::DecoderOutput out = model.decode(ctx, enc, cache, tape.constant_copy(in.noisy.data(), ag::Shape{B, M, cfg.future, 4}), in.t);
    LossTerms t = objective.loss(ctx, out, b, in);
    v.loss = t.total.value()[0] * B, v.l1 = t.l1 * B, v.continuity = t.continuity * B, v.bce = t.bce * B;
    v.accuracy = t.accuracy * B;
    // (2) one call at t_max for every group: what the sampler's first step sees.
    NoisedInputs top = objective.noise_at(b, t_max, rng);
    nn::DecoderOutput o2 = model.decode(ctx, enc, cache, tape.constant_copy(top.noisy.data(), ag::Shape{B, M, cfg.future, 4}), top.t);
    const std::vector<float> plans = plans_in_metres(o2.traj.value(), N, L, stats);
    for (int64_t i = 0; i < B; ++i) {
      const float* gt = &b.ego_agent_future[size_t(i * P * 3)];
      const float* logits = o2.logits.value().data() + i * M;
      const int64_t best = std::max_element(logits, logits + M) - logits;
      auto [ade, fde] = displacement(&plans[size_t((i * M + best) * P * 3)], gt, P);
      v.top_ade += ade, v.top_fde += fde;
      double min_ade = 1e300, min_fde = 1e300;
      for (int64_t m = 0; m < M; ++m) {
        auto [a, f] = displacement(&plans[size_t((i * M + m) * P * 3)], gt, P);
        min_ade = std::min(min_ade, a), min_fde = std::min(min_fde, f);
      }
      v.min_ade += min_ade, v.min_fde += min_fde;
    }
    v.samples = int(B);
  };
  const int64_t nb = int64_t(batches.size());
  // Always inside a parallel region: kernels then run single-threaded, so the figures do not depend on
  // the thread count.
  parallel_for_ordered(nb, 0, one);
  ValMetrics v;
  for (const ValMetrics& p : per) {
    v.samples += p.samples, v.loss += p.loss, v.l1 += p.l1, v.continuity += p.continuity, v.bce += p.bce;
    v.accuracy += p.accuracy, v.top_ade += p.top_ade, v.top_fde += p.top_fde, v.min_ade += p.min_ade, v.min_fde += p.min_fde;
  }
  if (v.samples > 0) {
    const double n = v.samples;
    for (double* x : {&v.loss, &v.l1, &v.continuity, &v.bce, &v.accuracy, &v.top_ade, &v.top_fde, &v.min_ade, &v.min_fde}) *x /= n;
  }
  return v;
}

}  // namespace tddm::train
