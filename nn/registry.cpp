#include "nn/registry.h"

#include <algorithm>
#include <cmath>

#include "util/rng.h"

namespace tddm::nn {

Param Registry::declare(const std::string& name, Shape shape, Init init) {
  Param p = store_.declare(name, shape);
  inits_.push_back(init);
  return p;
}

void Registry::initialize(uint64_t seed) {
  Rng rng(seed);
  for (int i = 0; i < store_.count(); ++i) {
    Tensor<float> v = store_.value(Param{i});
    switch (inits_[i]) {
      case Init::Zeros: v.fill(0.0f); break;
      case Init::Ones: v.fill(1.0f); break;
      case Init::Normal002:
        for (float& x : v) x = float(rng.normal(0.0, 0.02));
        break;
      case Init::XavierUniform: {
        const int64_t fan_out = v.dim(0), fan_in = v.numel() / fan_out;
        const double a = std::sqrt(6.0 / double(fan_in + fan_out));
        for (float& x : v) x = float(rng.uniform(-a, a));
        break;
      }
    }
  }
}

int64_t Registry::count(const std::string& prefix) const {
  int64_t n = 0;
  for (const auto& e : store_.entries())
    if (e.name.compare(0, prefix.size(), prefix) == 0) n += e.shape.numel();
  return n;
}

int Registry::freeze(const std::string& prefix) {
  frozen_.resize(size_t(store_.count()), false);
  int n = 0;
  for (int i = 0; i < store_.count(); ++i)
    if (store_.entry(i).name.starts_with(prefix)) frozen_[size_t(i)] = true, ++n;
  return n;
}

std::vector<uint8_t> Registry::frozen_mask() const {
  if (frozen_.empty()) return {};
  std::vector<uint8_t> mask(size_t(store_.numel()), 0);
  for (int i = 0; i < store_.count(); ++i)
    if (frozen_[size_t(i)]) {
      const auto& e = store_.entry(i);
      std::fill(mask.begin() + e.offset, mask.begin() + e.offset + e.shape.numel(), uint8_t(1));
    }
  return mask;
}

}  // namespace tddm::nn
