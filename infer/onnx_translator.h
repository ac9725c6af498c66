// The tape-to-ONNX translator's internals, shared by onnx_graph.cpp (dims, names, bookkeeping) and
// onnx_ops.cpp (one ONNX pattern per engine op). Not part of the interface: include onnx_graph.h.
#pragma once
#include <map>
#include <set>
#include <tuple>

#include "infer/onnx_graph.h"
#include "util/error.h"

namespace tddm::onnx::detail {

using Tape = ag::Tape<float>;
using Node = ag::Node<float>;

// A dimension as c * prod_k symbol_k ^ e_k (e_k in {0, 1}).
struct Monomial {
  int64_t c = 1;
  std::vector<int> e;
  bool dynamic() const {
    for (int x : e)
      if (x) return true;
    return false;
  }
  bool operator<(const Monomial& o) const { return std::tie(c, e) < std::tie(o.c, o.e); }
};

class Translator {
 public:
  Translator(const std::vector<Symbol>& symbols, const Trace& base, const std::vector<Trace>& variants,
             const std::map<const float*, std::string>& params)
      : symbols_(symbols), base_(base), variants_(variants), params_(params), tape_(*base.tape) {
    TDDM_CHECK(variants.size() == symbols.size(), "onnx: ", variants.size(), " variant traces for ", symbols.size(), " symbols");
    for (const Trace& v : variants) {
      TDDM_CHECK(v.tape->num_nodes() == tape_.num_nodes(), "onnx: the traced graph changes with the sizes (",
                 tape_.num_nodes(), " nodes against ", v.tape->num_nodes(), ")");
      for (int id = 0; id < int(tape_.num_nodes()); ++id)
        TDDM_CHECK(std::string(v.tape->node(id).op) == tape_.node(id).op, "onnx: node ", id, " is '", tape_.node(id).op,
                   "' in one trace and '", v.tape->node(id).op, "' in another");
    }
    for (const auto& [name, id] : base.inputs) input_name_[id] = name;
    for (const auto& [name, id] : base.outputs) output_name_[id] = name;
  }

  GraphDef run(const std::string& name) {
    g_.name = name;
    mark_needed();
    for (const auto& [input, id] : base_.inputs) g_.inputs.push_back(value_info(input, id));
    for (int id = 0; id < int(tape_.num_nodes()); ++id)
      if (needed_.count(id) && !input_name_.count(id)) translate(id);
    for (const auto& [output, id] : base_.outputs) g_.outputs.push_back(value_info(output, id));
    return std::move(g_);
  }

 private:
  const Node& node(int id) const { return tape_.node(id); }
  int input_id(int id, int i) const { return tape_.input_id(node(id), i); }
  const ag::Shape& shape(int id) const { return node(id).value.shape(); }

  // ---- the dynamic dimensions ----
  Monomial dim(int id, int axis) const {
    Monomial m;
    m.e.assign(symbols_.size(), 0);
    const int64_t d0 = shape(id)[axis];
    int64_t divisor = 1;
    for (size_t k = 0; k < symbols_.size(); ++k) {
      const int64_t v0 = base_.symbol_values[k], v1 = variants_[k].symbol_values[k];
      const int64_t d1 = variants_[k].tape->node(id).value.shape()[axis];
      if (d1 == d0) continue;
      TDDM_CHECK(d1 * v0 == d0 * v1, "onnx: dim ", axis, " of node ", id, " ('", node(id).op, "') goes from ", d0, " to ", d1,
                 " when ", symbols_[k].name, " goes from ", v0, " to ", v1, ": not proportional");
      m.e[k] = 1, divisor *= v0;
    }
    TDDM_CHECK(d0 % divisor == 0, "onnx: dim ", axis, " of node ", id, " is not a multiple of its symbols");
    m.c = d0 / divisor;
    return m;
  }
  bool any_dynamic(int id) const {
    for (int a = 0; a < shape(id).ndim(); ++a)
      if (dim(id, a).dynamic()) return true;
    return false;
  }
  std::string label(const Monomial& m) const {
    std::string s = m.c == 1 ? "" : std::to_string(m.c);
    for (size_t k = 0; k < m.e.size(); ++k)
      if (m.e[k]) s += (s.empty() ? "" : "*") + symbols_[k].name;
    return s;
  }
  ValueInfo value_info(const std::string& name, int id) const {
    ValueInfo v{name, DType::Float, {}};
    for (int a = 0; a < shape(id).ndim(); ++a) {
      const Monomial m = dim(id, a);
      if (m.dynamic()) v.dims.emplace_back(label(m));
      else v.dims.emplace_back(m.c);
    }
    return v;
  }

  // ---- emitting ----
  std::string fresh() { return "t" + std::to_string(counter_++); }
  std::string emit(const std::string& op, std::vector<std::string> ins, std::vector<Attribute> attrs = {}, std::string out = "") {
    if (out.empty()) out = fresh();
    g_.nodes.push_back({op, out + "_" + op, std::move(ins), {out}, std::move(attrs)});
    return out;
  }
  std::string ints(const std::vector<int64_t>& v) {
    auto it = int_consts_.find(v);
    if (it != int_consts_.end()) return it->second;
    const std::string name = "i64_" + std::to_string(int_consts_.size());
    g_.initializers.push_back(int64_tensor(name, v));
    return int_consts_[v] = name;
  }
  std::string scalar(float f) {  // a 0-d float constant, broadcast against anything
    auto it = float_consts_.find(f);
    if (it != float_consts_.end()) return it->second;
    const std::string name = "f32_" + std::to_string(float_consts_.size());
    g_.initializers.push_back(float_tensor(name, {}, &f));
    return float_consts_[f] = name;
  }
  std::string symbol_value(size_t k) {  // [1] int64: the symbol's run-time size
    if (!symbol_tensor_[k].empty()) return symbol_tensor_[k];
    const Symbol& s = symbols_[k];
    return symbol_tensor_[k] = emit("Shape", {s.input}, {attr_int("start", s.axis), attr_int("end", s.axis + 1)}, "size_" + s.name);
  }
  std::string dim_value(const Monomial& m) {  // [1] int64
    auto it = dim_tensor_.find(m);
    if (it != dim_tensor_.end()) return it->second;
    std::string v = m.c == 1 ? "" : ints({m.c});
    for (size_t k = 0; k < m.e.size(); ++k)
      if (m.e[k]) v = v.empty() ? symbol_value(k) : emit("Mul", {v, symbol_value(k)});
    return dim_tensor_[m] = v;
  }
  // The output shape of node id as an int64 tensor: constant, with -1 for a single dynamic dim, or
  // computed from the symbols.
  std::string shape_tensor(int id) {
    std::vector<Monomial> dims;
    int n_dynamic = 0;
    for (int a = 0; a < shape(id).ndim(); ++a) dims.push_back(dim(id, a)), n_dynamic += dims.back().dynamic();
    std::vector<int64_t> fixed;
    for (const Monomial& m : dims) fixed.push_back(m.dynamic() ? -1 : m.c);
    if (n_dynamic <= 1) return ints(fixed);
    std::vector<std::string> parts;
    for (const Monomial& m : dims) parts.push_back(m.dynamic() ? dim_value(m) : ints({m.c}));
    return emit("Concat", parts, {attr_int("axis", 0)});
  }

  // ---- which nodes the outputs need ----
  int node_of_tensor(const ag::Tensor<float>& t) const {
    for (int id = 0; id < int(tape_.num_nodes()); ++id)
      if (node(id).value.data() == t.data() && node(id).value.shape() == t.shape()) return id;
    ::tddm::fail("onnx: a mask tensor ", t.shape().str(), " is no node's value (host data cannot enter the graph)");
  }
  std::vector<int> deps(int id) const {
    std::vector<int> d;
    for (int i = 0; i < node(id).n_in; ++i) d.push_back(input_id(id, i));
    const std::string op = node(id).op;
    if (op == "attention" && !node(id).saved[1].empty()) d.push_back(node_of_tensor(node(id).saved[1]));
    if (op == "masked_fill") d.push_back(node_of_tensor(node(id).saved[0]));
    return d;
  }
  void mark_needed() {
    std::vector<int> stack;
    for (const auto& [n, id] : base_.outputs) stack.push_back(id);
    while (!stack.empty()) {
      const int id = stack.back();
      stack.pop_back();
      if (!needed_.insert(id).second || input_name_.count(id)) continue;
      for (int d : deps(id)) stack.push_back(d);
    }
    for (const auto& [n, id] : base_.inputs)
      TDDM_CHECK(needed_.count(id), "onnx: graph input '", n, "' does not reach any output");
  }
  std::string value(int id) {  // the ONNX name of a translated node's value
    if (input_name_.count(id)) return input_name_[id];
    auto it = value_name_.find(id);
    TDDM_CHECK(it != value_name_.end(), "onnx: node ", id, " used before it was translated");
    return it->second;
  }
  std::string out_name(int id) {
    auto it = output_name_.find(id);
    return it != output_name_.end() ? it->second : "v" + std::to_string(id);
  }
  std::string mask_of(const ag::Tensor<float>& t) { return value(node_of_tensor(t)); }

  void translate(int id);
  std::string leaf(int id);
  std::string filled(int64_t n, float v);
  std::string modulated(int id, const std::string& x, int shift_id, int scale_id, bool normalize);
  std::string attention(int id);
  std::string heading_unit(const std::string& x);
  std::string timestep_embedding(int id);
  std::string transposed(const std::string& weight) {
    auto it = transposed_.find(weight);
    if (it != transposed_.end()) return it->second;
    return transposed_[weight] = emit("Transpose", {weight}, {attr_ints("perm", {1, 0})}, weight + "^T");
  }

  const std::vector<Symbol>& symbols_;
  const Trace& base_;
  const std::vector<Trace>& variants_;
  const std::map<const float*, std::string>& params_;
  const Tape& tape_;
  GraphDef g_;
  std::map<int, std::string> input_name_, output_name_, value_name_;
  std::set<int> needed_;
  std::set<std::string> initialized_;
  std::map<std::vector<int64_t>, std::string> int_consts_;
  std::map<float, std::string> float_consts_;
  std::map<Monomial, std::string> dim_tensor_;
  std::map<std::string, std::string> transposed_;
  std::vector<std::string> symbol_tensor_ = std::vector<std::string>(symbols_.size());
  int counter_ = 0;
};

}  // namespace tddm::onnx::detail
