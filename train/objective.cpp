#include "train/objective.h"

#include <array>
#include <cmath>
#include <limits>

#include "autograd/ops.h"
#include "util/error.h"

namespace tddm::train {

namespace ag = tddm::ag;

Objective::Objective(const TrainConfig& cfg, std::vector<float> anchors, std::vector<float> current_pose)
    : obj_(cfg.objective),
      M_(cfg.model.decoder.anchors),
      N_(cfg.model.decoder.segments),
      G_(cfg.model.decoder.groups),
      L_(cfg.model.segment_len()),
      anchors_(std::move(anchors)),
      current_(std::move(current_pose)) {
  TDDM_CHECK(int64_t(anchors_.size()) == M_ * cfg.model.future * 4, "objective: ", anchors_.size() / (cfg.model.future * 4),
             " anchors given, the model has decoder.anchors = ", M_);
  TDDM_CHECK(current_.size() == 4, "objective: the current pose needs 4 values");
}

std::vector<int64_t> Objective::labels(const data::SceneBatch& b) const {
  std::vector<int64_t> out(size_t(b.size));
  const int64_t P = N_ * L_;
  for (int i = 0; i < b.size; ++i) {
    const float* gt = &b.ego_future_traj[size_t(i) * P * 4];
    double best = std::numeric_limits<double>::infinity();
    for (int64_t m = 0; m < M_; ++m) {
      const float* a = &anchors_[m * P * 4];
      double d = 0;
      for (int64_t p = 0; p < P; ++p) {
        const double dx = gt[p * 4] - a[p * 4], dy = gt[p * 4 + 1] - a[p * 4 + 1];
        d += dx * dx + dy * dy;
      }
      if (d < best) best = d, out[i] = m;
    }
  }
  return out;
}

// x_t = alpha(t_g) anchor + sigma(t_g) eps, eps fresh for every anchor, segment and value.
void Objective::noise_anchors(NoisedInputs& in, int64_t B, Rng& rng) const {
  const int64_t P = N_ * L_, seg_per_group = N_ / G_;
  in.noisy.resize(size_t(B * M_ * P * 4));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t m = 0; m < M_; ++m)
      for (int64_t p = 0; p < P; ++p) {
        const int64_t g = (p / L_) / seg_per_group;
        const double t = in.t[(b * M_ + m) * G_ + g];
        const double a = sched_.alpha(t), s = sched_.sigma(t);
        for (int c = 0; c < 4; ++c) {
          const size_t i = size_t(((b * M_ + m) * P + p) * 4 + c);
          in.noisy[i] = float(a * anchors_[(m * P + p) * 4 + c] + s * rng.normal());
        }
      }
}

NoisedInputs Objective::noise(const data::SceneBatch& b, Rng& rng) const {
  NoisedInputs in;
  in.label = labels(b);
  const int64_t B = b.size;
  in.t.resize(size_t(B * M_ * G_));
  for (int64_t i = 0; i < B; ++i) {
    // One t per group (independent noise) or one t for the whole trajectory, shared by all anchors.
    std::vector<double> tg(static_cast<size_t>(G_));
    for (int64_t g = 0; g < G_; ++g)
      tg[g] = (g == 0 || obj_.independent_noise) ? rng.uniform(obj_.t_min, obj_.t_max) : tg[0];
    for (int64_t m = 0; m < M_; ++m)
      for (int64_t g = 0; g < G_; ++g) in.t[(i * M_ + m) * G_ + g] = float(tg[g]);
  }
  noise_anchors(in, B, rng);
  return in;
}

NoisedInputs Objective::noise_at(const data::SceneBatch& b, double t, Rng& rng) const {
  NoisedInputs in;
  in.label = labels(b);
  in.t.assign(size_t(b.size * M_ * G_), float(t));
  noise_anchors(in, b.size, rng);
  return in;
}

std::vector<float> Objective::segment_targets(const data::SceneBatch& b) const {
  const int64_t P = N_ * L_, S = L_ + 1;
  std::vector<float> out(size_t(b.size * N_ * S * 4));
  for (int i = 0; i < b.size; ++i) {
    const float* gt = &b.ego_future_traj[size_t(i) * P * 4];
    for (int64_t n = 0; n < N_; ++n)
      for (int64_t j = 0; j < S; ++j) {
        const int64_t p = n * L_ + j - 1;  // the overlap point of segment 0 is the current pose
        const float* src = p < 0 ? current_.data() : gt + p * 4;
        std::copy(src, src + 4, &out[((i * N_ + n) * S + j) * 4]);
      }
  }
  return out;
}

// L1 with loss.channel_weights: sum of w_c |e| over every value, divided by the value count (not by
// the weights' sum), so a weight of 1 keeps a channel's gradient what it was and all ones is the
// unweighted mean bit for bit.
Var Objective::channel_weighted_l1(nn::Context& ctx, Var pred, const std::vector<float>& target) const {
  auto& tape = ctx.tape;
  const ag::Tensor<float> t = tape.constant_copy(target.data(), pred.shape()).value();
  const auto& w = obj_.channel_weights;
  if (w == std::array<double, 4>{1.0, 1.0, 1.0, 1.0}) return ag::l1_loss(pred, t);
  ag::Tensor<float> weight = tape.alloc(ag::Shape{1, 1, 1, 4});
  for (int c = 0; c < 4; ++c) weight[c] = float(w[c]);
  return ag::scale(ag::l1_loss(pred, t, weight), (w[0] + w[1] + w[2] + w[3]) / 4.0);
}

// loss.kept_slot's term: the channel-weighted L1 of each sample's top-scored slot against the
// expert, counted only where that slot is not the labelled one, over the batch's value count (as
// the labelled term: a batch with every top slot wrong weighs what the labelled term weighs).
Var Objective::kept_slot_l1(nn::Context& ctx, const nn::DecoderOutput& out, const std::vector<int64_t>& top,
                            const std::vector<int64_t>& label, const std::vector<float>& target) const {
  auto& tape = ctx.tape;
  Var pred = ag::gather(out.traj, 1, top, 1);  // [B, 1, N S, 4]
  const int64_t B = pred.dim(0);
  const auto& w = obj_.channel_weights;
  ag::Tensor<float> weight = tape.alloc(ag::Shape{B, 1, 1, 4});
  int64_t wrong = 0;
  for (int64_t i = 0; i < B; ++i) {
    const bool off = top[size_t(i)] != label[size_t(i)];
    wrong += off;
    for (int c = 0; c < 4; ++c) weight[i * 4 + c] = off ? float(w[c]) : 0.0f;
  }
  const ag::Tensor<float> t = tape.constant_copy(target.data(), pred.shape()).value();
  // l1_loss divides by the weights' sum over the values: wrong N (L + 1) sum(w); rescaled to B N (L + 1) 4.
  return ag::scale(ag::l1_loss(pred, t, weight), double(wrong) / double(B) * (w[0] + w[1] + w[2] + w[3]) / 4.0);
}

LossTerms Objective::loss(nn::Context& ctx, const nn::DecoderOutput& out, const data::SceneBatch& b,
                          const NoisedInputs& in) const {
  auto& tape = ctx.tape;
  const int64_t B = b.size, S = L_ + 1;
  LossTerms terms;
  // L1 of the labelled anchor's prediction against the ground truth (overlap points included).
  Var pred = ag::gather(out.traj, 1, in.label, 1);  // [B, 1, N S, 4]
  const std::vector<float> target = segment_targets(b);
  Var l1 = channel_weighted_l1(ctx, pred, target);
  Var total = l1;
  terms.l1 = l1.value()[0];
  // Continuity: the last point of group g against the first (overlap) point of group g + 1.
  if (G_ > 1) {
    Var seg = ag::reshape(pred, ag::Shape{B, N_, S, 4});
    std::vector<Var> gaps;
    const int64_t per = N_ / G_;
    for (int64_t g = 0; g + 1 < G_; ++g) {
      Var end = ag::slice(ag::slice(seg, 1, (g + 1) * per - 1, 1), 2, S - 1, 1);
      Var start = ag::slice(ag::slice(seg, 1, (g + 1) * per, 1), 2, 0, 1);
      gaps.push_back(ag::sub(end, start));
    }
    Var gap = gaps.size() == 1 ? gaps[0] : ag::concat(gaps, 1);  // [B, G - 1, 1, 4]
    // Sum of |gap| over the boundaries, divided by the L1 term's count (N (L + 1) 4 values per
    // sample), so that with gamma = 1 a boundary value weighs what one supervised value weighs.
    // (Normalized per boundary instead, it weighed N (L + 1) = 84 times more: the two overlapping
    // outputs then locked onto one constant and the plan's point before each group boundary was
    // input-independent, 15 m off at 2 s.)
    // l1_loss is the mean over B (G - 1) 4 values; rescaled to B N (L + 1) 4.
    Var cont = ag::scale(ag::l1_loss(gap, tape.alloc_zeroed(gap.shape())), double(G_ - 1) / double(N_ * S));
    terms.continuity = cont.value()[0];
    total = ag::add(total, ag::scale(cont, obj_.gamma));
  }
  // BCE of every anchor's logit against [k = k*], mean over anchors and samples.
  ag::Tensor<float> onehot = tape.alloc_zeroed(out.logits.shape());
  for (int64_t i = 0; i < B; ++i) onehot[i * M_ + in.label[i]] = 1.0f;
  Var bce = ag::bce_with_logits(out.logits, onehot);
  terms.bce = bce.value()[0];
  total = ag::add(total, ag::scale(bce, obj_.lambda));
  std::vector<int64_t> top(static_cast<size_t>(B));
  int correct = 0;
  for (int64_t i = 0; i < B; ++i) {
    const float* row = out.logits.value().data() + i * M_;
    top[size_t(i)] = std::max_element(row, row + M_) - row;
    correct += top[size_t(i)] == in.label[i];
  }
  terms.accuracy = B ? double(correct) / double(B) : 0.0;
  if (obj_.kept_slot > 0 && correct < B) {
    Var kept = kept_slot_l1(ctx, out, top, in.label, target);
    terms.kept_slot = kept.value()[0];
    total = ag::add(total, ag::scale(kept, obj_.kept_slot));
  }
  terms.total = total;
  return terms;
}

}  // namespace tddm::train
