#include "train/optimizer.h"

#include <algorithm>
#include <cmath>

#include "autograd/kernels.h"
#include "util/error.h"

namespace tddm::train {

void AdamW::step(std::vector<float>& params, const std::vector<float>& grads, double lr, const OptimConfig& o) {
  TDDM_CHECK(params.size() == grads.size() && params.size() == m_.size(), "AdamW: ", params.size(), " parameters, ",
             grads.size(), " gradients, state for ", m_.size());
  ++t_;
  const float decay = float(1.0 - lr * o.weight_decay);
  const float b1 = float(o.beta1), b2 = float(o.beta2);
  const double bc1 = 1.0 - std::pow(o.beta1, double(t_)), bc2 = 1.0 - std::pow(o.beta2, double(t_));
  const float step_size = float(lr / bc1), bc2_sqrt = float(std::sqrt(bc2)), eps = float(o.eps);
  float* p = params.data();
  const float* g = grads.data();
  float *m = m_.data(), *v = v_.data();
  TDDM_CHECK(frozen_.empty() || frozen_.size() == params.size(), "AdamW: a frozen mask of ", frozen_.size(),
             " values for ", params.size(), " parameters");
  const uint8_t* frozen = frozen_.empty() ? nullptr : frozen_.data();
  ag::parallel_for(int64_t(params.size()), 8, [&](int64_t i) {
    if (frozen && frozen[i]) return;
    p[i] *= decay;                                     // decoupled weight decay
    m[i] += (1.0f - b1) * (g[i] - m[i]);               // m = b1 m + (1 - b1) g (torch's lerp)
    v[i] = b2 * v[i] + (1.0f - b2) * g[i] * g[i];      // v = b2 v + (1 - b2) g^2
    const float denom = std::sqrt(v[i]) / bc2_sqrt + eps;  // eps after the bias-corrected sqrt
    p[i] -= step_size * m[i] / denom;
  });
}

double clip_grad_norm(std::vector<float>& grads, double max_norm) {
  double sq = 0;
  ag::chunked_column_reduce<double>(int64_t(grads.size()), 1, &sq, [&](int64_t i, double* acc) {
    acc[0] += double(grads[i]) * double(grads[i]);
  });
  const double norm = std::sqrt(sq);
  if (max_norm > 0 && std::isfinite(norm)) {
    const double coef = max_norm / (norm + 1e-6);
    if (coef < 1.0) {
      const float c = float(coef);
      for (float& g : grads) g *= c;
    }
  }
  return norm;
}

double learning_rate(const OptimConfig& o, int64_t step, int64_t total_steps) {
  if (step < o.warmup_steps) return o.lr * double(step + 1) / double(o.warmup_steps);
  if (o.schedule == "constant" || total_steps <= o.warmup_steps) return o.lr;
  const double progress = std::min(1.0, double(step - o.warmup_steps) / double(total_steps - o.warmup_steps));
  return o.min_lr + 0.5 * (o.lr - o.min_lr) * (1.0 + std::cos(M_PI * progress));
}

double ema_decay(const OptimConfig& o, int64_t step) {
  if (!o.ema_warmup) return o.ema_decay;
  return std::min(o.ema_decay, (1.0 + double(step)) / (10.0 + double(step)));
}

void ema_update(std::vector<float>& ema, const std::vector<float>& params, double decay) {
  const float w = float(1.0 - decay);
  float* e = ema.data();
  const float* p = params.data();
  ag::parallel_for(int64_t(ema.size()), 4, [&](int64_t i) { e[i] += w * (p[i] - e[i]); });
}

}  // namespace tddm::train
