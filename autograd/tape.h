// The tape: ops append nodes in the forward pass (a topological order by construction); backward()
// walks the nodes in reverse and runs each one's backward function, which accumulates (+=) into the
// gradients of its inputs, so a value used several times receives the sum of its gradients.
// Activations and gradients come from the tape's arena; reset() recycles both for the next step.
#pragma once
#include <array>
#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "autograd/arena.h"
#include "autograd/tensor.h"

namespace tddm::ag {

template <class T>
class Tape;
template <class T>
struct Node;
template <class T>
using BackwardFn = void (*)(Tape<T>&, Node<T>&);

template <class T>
struct Node {
  const char* op = "";
  Tensor<T> value;
  Tensor<T> grad;                  // empty until a gradient reaches this node
  BackwardFn<T> backward = nullptr;
  int in_begin = 0, n_in = 0;      // inputs: tape.input_id(node, i)
  std::array<Tensor<T>, 3> saved;  // what backward needs besides inputs and output (statistics, ...)
  std::array<int64_t, 8> iarg{};   // integer attributes (axes, sizes, flags)
  std::array<double, 4> farg{};    // real attributes (eps, scales)
  const int64_t* index = nullptr;  // arena-held indices (gather)
  bool requires_grad = false;
  bool persistent_grad = false;    // grad aliases a parameter's gradient buffer
};

// A handle to a node: cheap to copy, valid until the tape is reset.
template <class T>
class Var {
 public:
  Var() = default;
  Var(Tape<T>* tape, int id) : tape_(tape), id_(id) {}
  Tape<T>* tape() const { return tape_; }
  int id() const { return id_; }
  bool valid() const { return tape_ != nullptr; }
  const Tensor<T>& value() const;
  const Shape& shape() const { return value().shape(); }
  int64_t dim(int axis) const { return shape()[axis]; }
  int ndim() const { return shape().ndim(); }
  bool requires_grad() const;
  // The accumulated gradient after backward (empty if none reached this node).
  Tensor<T> grad() const;

 private:
  Tape<T>* tape_ = nullptr;
  int id_ = -1;
};

template <class T>
class Tape {
 public:
  Tape() {
    nodes_.reserve(4096);
    inputs_.reserve(8192);
  }
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  // ---- storage ----
  Tensor<T> alloc(Shape s) { return Tensor<T>(arena_.alloc(size_t(s.numel())), s); }
  Tensor<T> alloc_zeroed(Shape s) {
    Tensor<T> t = alloc(s);
    t.zero();
    return t;
  }
  int64_t* alloc_index(size_t n) {
    // Indices share the arena: 8-byte integers in T-sized slots.
    const size_t slots = (n * sizeof(int64_t) + sizeof(T) - 1) / sizeof(T);
    return reinterpret_cast<int64_t*>(arena_.alloc(slots));
  }

  // ---- leaves ----
  // A value that needs no gradient (inputs, masks, targets). The view must outlive the step.
  Var<T> constant(Tensor<T> value) { return push_leaf("constant", value, false); }
  // Copies data into the arena first.
  Var<T> constant_copy(const T* data, Shape s) {
    Tensor<T> t = alloc(s);
    std::copy(data, data + s.numel(), t.data());
    return constant(t);
  }
  // A leaf whose gradient is wanted (tests, inputs of interest); its grad lives in the arena.
  Var<T> leaf(Tensor<T> value) { return push_leaf("leaf", value, grad_enabled_); }
  // A parameter: gradients accumulate into its persistent buffer.
  Var<T> param(Tensor<T> value, Tensor<T> grad) {
    Var<T> v = push_leaf("param", value, grad_enabled_);
    if (grad_enabled_) {
      nodes_[v.id()].grad = grad;
      nodes_[v.id()].persistent_grad = true;
    }
    return v;
  }

  // ---- recording ----
  // Appends an op's node. It requires a gradient iff gradients are enabled and any input requires one.
  Var<T> record(const char* op, Tensor<T> out, std::initializer_list<Var<T>> inputs, BackwardFn<T> fn) {
    return record_span(op, out, inputs.begin(), int(inputs.size()), fn);
  }
  Var<T> record_span(const char* op, Tensor<T> out, const Var<T>* inputs, int n, BackwardFn<T> fn) {
    Node<T> node;
    node.op = op;
    node.value = out;
    node.in_begin = int(inputs_.size());
    node.n_in = n;
    bool any = false;
    for (int i = 0; i < n; ++i) {
      TDDM_CHECK(inputs[i].tape() == this, op, ": input ", i, " belongs to another tape");
      inputs_.push_back(inputs[i].id());
      any = any || nodes_[inputs[i].id()].requires_grad;
    }
    node.requires_grad = grad_enabled_ && any && fn != nullptr;
    node.backward = node.requires_grad ? fn : nullptr;
    nodes_.push_back(node);
    if (profiling_) profile_tick(op, false);
    return Var<T>(this, int(nodes_.size()) - 1);
  }

  Node<T>& node(int id) { return nodes_[id]; }
  Node<T>& node(Var<T> v) { return nodes_[v.id()]; }
  const Node<T>& node(int id) const { return nodes_[id]; }
  int input_id(const Node<T>& n, int i) const { return inputs_[n.in_begin + i]; }
  Node<T>& input(const Node<T>& n, int i) { return nodes_[input_id(n, i)]; }
  const Tensor<T>& input_value(const Node<T>& n, int i) { return input(n, i).value; }
  bool input_needs_grad(const Node<T>& n, int i) { return input(n, i).requires_grad; }
  // The gradient of input i, zero-allocated on first use.
  Tensor<T> input_grad(const Node<T>& n, int i) { return grad_of(input_id(n, i)); }
  Tensor<T> grad_of(int id) {
    Node<T>& nd = nodes_[id];
    if (nd.grad.empty()) nd.grad = alloc_zeroed(nd.value.shape());
    return nd.grad;
  }

  // ---- backward ----
  // Seeds d(out) with `seed` (ones for a scalar when omitted) and runs every backward in reverse.
  void backward(Var<T> out, Tensor<T> seed = {}) {
    TDDM_CHECK(out.tape() == this, "backward: variable belongs to another tape");
    Node<T>& root = nodes_[out.id()];
    if (!root.requires_grad) return;
    Tensor<T> g = grad_of(out.id());
    if (seed.empty()) {
      TDDM_CHECK(root.value.numel() == 1, "backward: output ", root.value.shape().str(),
                 " is not a scalar; pass a seed gradient");
      g[0] += T(1);
    } else {
      TDDM_CHECK(seed.shape() == root.value.shape(), "backward: seed ", seed.shape().str(), " vs output ",
                 root.value.shape().str());
      // Raw pointers and a hoisted count: through g's own shape the loop re-read numel after every
      // store and ran scalar (a tenth of bench ops' linear backward at 2240 x 192).
      T* gd = g.data();
      const T* sd = seed.data();
      const int64_t count = g.numel();
      for (int64_t i = 0; i < count; ++i) gd[i] += sd[i];
    }
    if (profiling_) profile_last_ = Clock::now();
    for (int id = out.id(); id >= 0; --id) {
      Node<T>& nd = nodes_[id];
      if (nd.backward && !nd.grad.empty()) {
        nd.backward(*this, nd);
        if (profiling_) profile_tick(nd.op, true);
      }
    }
  }

  // ---- profiling: time per op kind, forward (time since the previous record) and backward ----
  struct OpTime {
    double forward_s = 0, backward_s = 0;
    int64_t calls = 0;
  };
  void set_profiling(bool on) {
    profiling_ = on;
    profile_last_ = Clock::now();
  }
  const std::map<std::string, OpTime>& profile() const { return profile_; }

  // Drops all nodes and recycles the arena (parameter gradients are untouched).
  void reset() {
    nodes_.clear();
    inputs_.clear();
    arena_.reset();
    flops_ = 0;
  }

  // Multiply-add FLOPs of the GEMM-bound ops recorded since the last reset (2 per multiply-add).
  double flops() const { return flops_; }
  void add_flops(double f) { flops_ += f; }

  bool grad_enabled() const { return grad_enabled_; }
  void set_grad_enabled(bool on) { grad_enabled_ = on; }
  size_t num_nodes() const { return nodes_.size(); }
  const Arena<T>& arena() const { return arena_; }

 private:
  using Clock = std::chrono::steady_clock;
  void profile_tick(const char* op, bool backward) {
    const auto now = Clock::now();
    OpTime& t = profile_[op];
    (backward ? t.backward_s : t.forward_s) += std::chrono::duration<double>(now - profile_last_).count();
    if (!backward) ++t.calls;
    profile_last_ = now;
  }

  Var<T> push_leaf(const char* op, Tensor<T> value, bool requires_grad) {
    Node<T> node;
    node.op = op;
    node.value = value;
    node.in_begin = int(inputs_.size());
    node.requires_grad = requires_grad;
    nodes_.push_back(node);
    if (profiling_) profile_last_ = Clock::now();
    return Var<T>(this, int(nodes_.size()) - 1);
  }

  std::vector<Node<T>> nodes_;
  std::vector<int> inputs_;
  Arena<T> arena_;
  bool grad_enabled_ = true;
  double flops_ = 0;
  bool profiling_ = false;
  Clock::time_point profile_last_;
  std::map<std::string, OpTime> profile_;
};

// Inference runs the same module code with nothing recorded for backward.
template <class T>
class NoGradGuard {
 public:
  explicit NoGradGuard(Tape<T>& tape) : tape_(tape), prev_(tape.grad_enabled()) { tape.set_grad_enabled(false); }
  ~NoGradGuard() { tape_.set_grad_enabled(prev_); }

 private:
  Tape<T>& tape_;
  bool prev_;
};

template <class T>
const Tensor<T>& Var<T>::value() const {
  return tape_->node(id_).value;
}
template <class T>
bool Var<T>::requires_grad() const {
  return tape_->node(id_).requires_grad;
}
template <class T>
Tensor<T> Var<T>::grad() const {
  return tape_->node(id_).grad;
}

}  // namespace tddm::ag
