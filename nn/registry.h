// Modules declare their parameters in a Registry under hierarchical names
// ("encoder.lane.mixer.0.token_mlp.fc1.weight"), each with its initializer; finalize() allocates the
// flat storage and initialize(seed) fills it in declaration order, so a seed fixes every weight.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "autograd/parameters.h"

namespace tddm::nn {

using ag::Param;
using ag::Shape;
using ag::Tape;
using ag::Tensor;
using Var = ag::Var<float>;

enum class Init {
  XavierUniform,  // Linear weights: U(-a, a), a = sqrt(6 / (fan_in + fan_out))
  Zeros,          // biases; adaLN and final projections (adaLN-Zero)
  Ones,           // LayerNorm weights
  Normal002,      // embeddings: N(0, 0.02)
};

class Registry {
 public:
  Param declare(const std::string& name, Shape shape, Init init);
  void finalize() { store_.finalize(); }
  void initialize(uint64_t seed);

  ag::ParameterStore<float>& store() { return store_; }
  const ag::ParameterStore<float>& store() const { return store_; }
  // Sum of parameter sizes whose name starts with prefix ("" = all).
  int64_t count(const std::string& prefix = "") const;

  // Frozen parameters enter the tape as constants: no gradient reaches them and no backward runs
  // for the work that only they need (a frozen pretrained encoder). Returns how many it froze.
  int freeze(const std::string& prefix);
  bool frozen(Param p) const { return !frozen_.empty() && frozen_[size_t(p.index)]; }
  // One flag per value of the flat storage (the optimizer's mask: an EMA of a value that never moves
  // stays equal to it); empty if none frozen.
  std::vector<uint8_t> frozen_mask() const;

 private:
  ag::ParameterStore<float> store_;
  std::vector<Init> inits_;
  std::vector<bool> frozen_;
};

// What a forward pass needs besides its inputs: the tape, the parameters, train/eval mode and a
// counter that gives each dropout its own seed (so a step is reproducible from the step seed).
struct Context {
  Tape<float>& tape;
  Registry& params;
  bool training = false;
  uint64_t dropout_seed = 0;
  uint64_t dropout_calls = 0;
  // Where parameter gradients accumulate: the store's buffer, or (data-parallel shards) a buffer of the
  // same layout owned by the shard.
  float* grad_base = nullptr;

  Var use(Param p) {
    auto& store = params.store();
    if (params.frozen(p)) return tape.constant(store.value(p));
    if (!grad_base) return store.use(tape, p);
    const auto& e = store.entry(p);
    return tape.param(store.value(p), Tensor<float>(grad_base + e.offset, e.shape));
  }
  uint64_t next_dropout_seed() { return dropout_seed * 0x9E3779B97F4A7C15ull + (++dropout_calls); }
};

// "a.b" + "c" -> "a.b.c"
inline std::string join(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}

}  // namespace tddm::nn
