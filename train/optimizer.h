// AdamW as torch.optim.AdamW computes it (decoupled decay first, eps added after the bias-corrected
// square root), global grad-norm clipping as torch.nn.utils.clip_grad_norm_, the learning-rate
// schedule (linear warm-up, then constant or cosine) and the EMA of the weights. Flat loops over the
// parameter store's single allocation.
#pragma once
#include <cstdint>
#include <vector>

#include "train/config.h"

namespace tddm::train {

class AdamW {
 public:
  explicit AdamW(size_t n = 0) : m_(n, 0.0f), v_(n, 0.0f) {}
  // One update of params with grads at learning rate lr.
  void step(std::vector<float>& params, const std::vector<float>& grads, double lr, const OptimConfig& o);
  int64_t steps() const { return t_; }
  std::vector<float>& m() { return m_; }
  std::vector<float>& v() { return v_; }
  void set_steps(int64_t t) { t_ = t; }
  // Values flagged 1 are left as they are: no weight decay, no update (frozen parameters).
  void set_frozen(std::vector<uint8_t> mask) { frozen_ = std::move(mask); }

 private:
  std::vector<float> m_, v_;
  std::vector<uint8_t> frozen_;
  int64_t t_ = 0;
};

// The global L2 norm of the gradients (summed in a fixed order); scales them down to max_norm when
// larger (coefficient max_norm / (norm + 1e-6), as torch). Returns the norm before clipping.
double clip_grad_norm(std::vector<float>& grads, double max_norm);

// Learning rate at step (0-based): lr (step + 1) / warmup during warm-up, then lr, or a cosine from lr
// to min_lr over the remaining steps up to total_steps.
double learning_rate(const OptimConfig& o, int64_t step, int64_t total_steps);

// EMA decay at step: min(decay, (1 + step) / (10 + step)) with warm-up, else decay.
double ema_decay(const OptimConfig& o, int64_t step);
// ema <- decay ema + (1 - decay) params
void ema_update(std::vector<float>& ema, const std::vector<float>& params, double decay);

}  // namespace tddm::train
