// One ONNX pattern per engine op (opset 17). Each reads the node's inputs, attributes and shapes as
// the op's forward in autograd/ops_*.cpp left them, and writes the same arithmetic.
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>

#include "infer/onnx_translator.h"

namespace tddm::onnx::detail {

namespace {
int64_t last(const ag::Shape& s) { return s[s.ndim() - 1]; }
}  // namespace

// A constant vector [n] of one value (LayerNorm's scale and bias where the engine has none).
std::string Translator::filled(int64_t n, float v) {
  // Other values are named by their bits: a decimal rendering would give 1e-7 and 2e-7 one name.
  char bits[16];
  std::snprintf(bits, sizeof bits, "%08x_", std::bit_cast<uint32_t>(v));
  const std::string name = (v == 1.0f ? "ones_" : v == 0.0f ? "zeros_" : "fill_" + std::string(bits)) + std::to_string(n);
  if (initialized_.insert(name).second) {
    const std::vector<float> values(size_t(n), v);
    g_.initializers.push_back(float_tensor(name, {n}, values.data()));
  }
  return name;
}

// A leaf: a parameter (an initializer under its safetensors name) or a constant that does not vary
// with the symbols (an initializer of its value). Graph inputs never come here.
std::string Translator::leaf(int id) {
  const Node& n = node(id);
  auto p = params_.find(n.value.data());
  if (p != params_.end()) {
    if (initialized_.insert(p->second).second)
      g_.initializers.push_back(float_tensor(p->second, n.value.shape().vec(), n.value.data()));
    return p->second;
  }
  TDDM_CHECK(std::string(n.op) != "param", "onnx: parameter node ", id, " ", n.value.shape().str(), " has no name");
  TDDM_CHECK(!any_dynamic(id), "onnx: constant node ", id, " ", n.value.shape().str(),
             " changes with the batch or anchor count: host data would be baked into the graph");
  const std::string name = "const_" + std::to_string(id);
  g_.initializers.push_back(float_tensor(name, n.value.shape().vec(), n.value.data()));
  return name;
}

// x * (1 + scale) + shift (after a LayerNorm without affine when normalize), shift and scale
// [R, P, D] over x [R, S, D] in P groups of S / P tokens.
std::string Translator::modulated(int id, const std::string& x_in, int shift_id, int scale_id, bool normalize) {
  const ag::Shape& xs = shape(id);
  const int64_t S = xs[1], D = xs[2], P = shape(shift_id)[1];
  std::string x = x_in;
  if (normalize) {
    x = emit("LayerNormalization", {x, filled(D, 1.0f), filled(D, 0.0f)}, {attr_int("axis", -1), attr_float("epsilon", float(node(id).farg[0]))});
  }
  std::string shift = value(shift_id), scale = value(scale_id);
  if (P > 1) {  // [R, S, D] -> [R, P, S / P, D]; parameters [R, P, 1, D]
    x = emit("Reshape", {x, ints({-1, P, S / P, D})});
    shift = emit("Unsqueeze", {shift, ints({2})}), scale = emit("Unsqueeze", {scale, ints({2})});
  }
  std::string y = emit("Add", {emit("Mul", {x, emit("Add", {scale, this->scalar(1.0f)})}), shift});
  return P > 1 ? emit("Reshape", {y, ints({-1, S, D})}) : y;
}

// Multi-head scaled dot-product attention, q [B, Tq, D], k and v [B, Tk, D]; the key mask [B, Tk]
// adds -inf to hidden keys, and a query that sees no key returns zeros, as the engine's op does.
std::string Translator::attention(int id) {
  const Node& n = node(id);
  const int64_t H = n.iarg[4], D = n.iarg[3], dh = D / H;
  TDDM_CHECK(n.iarg[5] == 0 && n.iarg[6] == 0, "onnx: node ", id, ": block-masked attention has no export");
  auto heads = [&](int i, std::vector<int64_t> perm) {
    return emit("Transpose", {emit("Reshape", {value(input_id(id, i)), ints({0, 0, H, dh})})}, {attr_ints("perm", perm)});
  };
  const std::string q = heads(0, {0, 2, 1, 3}), k = heads(1, {0, 2, 3, 1}), v = heads(2, {0, 2, 1, 3});
  std::string s = emit("Mul", {emit("MatMul", {q, k}), this->scalar(float(n.farg[0]))});  // [B, H, Tq, Tk]
  std::string visible;
  if (!n.saved[1].empty()) {
    const std::string mask = mask_of(n.saved[1]);                                       // [B, Tk]
    const std::string hidden = emit("Equal", {mask, this->scalar(0.0f)});
    const std::string bias = emit("Where", {hidden, this->scalar(-std::numeric_limits<float>::infinity()), this->scalar(0.0f)});
    s = emit("Add", {s, emit("Unsqueeze", {bias, ints({1, 2})})});
    const std::string any = emit("Greater", {emit("ReduceMax", {mask}, {attr_ints("axes", {1}), attr_int("keepdims", 1)}), this->scalar(0.0f)});
    visible = emit("Unsqueeze", {any, ints({2, 3})});                                   // [B, 1, 1, 1]
  }
  std::string p = emit("Softmax", {s}, {attr_int("axis", -1)});
  if (!visible.empty()) p = emit("Where", {visible, p, this->scalar(0.0f)});
  const std::string o = emit("Transpose", {emit("MatMul", {p, v})}, {attr_ints("perm", {0, 2, 1, 3})});  // [B, Tq, H, dh]
  return emit("Reshape", {o, ints({0, 0, D})}, {}, out_name(id));
}

// (dx, dy) -> (cos, sin) of atan2(dy, dx): (dx, dy) / r, and (1, 0) where r = 0 (ONNX has no atan2).
std::string Translator::heading_unit(const std::string& x) {
  const std::string dx = emit("Slice", {x, ints({0}), ints({1}), ints({-1})});
  const std::string dy = emit("Slice", {x, ints({1}), ints({2}), ints({-1})});
  const std::string r = emit("Sqrt", {emit("Add", {emit("Mul", {dx, dx}), emit("Mul", {dy, dy})})});
  const std::string moving = emit("Greater", {r, this->scalar(0.0f)});
  const std::string c = emit("Where", {moving, emit("Div", {dx, r}), this->scalar(1.0f)});
  const std::string s = emit("Where", {moving, emit("Div", {dy, r}), this->scalar(0.0f)});
  return emit("Concat", {c, s}, {attr_int("axis", -1)});
}

// t [N] -> [N, dim]: [cos(s f), sin(s f)], s = t * time_scale, f_i = exp(-ln(max_period) i / half).
std::string Translator::timestep_embedding(int id) {
  const Node& n = node(id);
  const int64_t dim = n.iarg[0], half = dim / 2;
  std::vector<float> f(static_cast<size_t>(half));
  for (int64_t i = 0; i < half; ++i) f[size_t(i)] = float(std::exp(-std::log(n.farg[0]) * double(i) / double(half)));
  const std::string freqs = "freqs_" + std::to_string(id);
  g_.initializers.push_back(float_tensor(freqs, {half}, f.data()));
  std::string t = value(input_id(id, 0));
  if (n.farg[1] != 1.0) t = emit("Mul", {t, this->scalar(float(n.farg[1]))});
  const std::string arg = emit("Mul", {emit("Unsqueeze", {t, ints({1})}), freqs});  // [N, half]
  std::vector<std::string> parts = {emit("Cos", {arg}), emit("Sin", {arg})};
  if (dim % 2) parts.push_back(emit("Mul", {emit("Slice", {arg, ints({0}), ints({1}), ints({1})}), this->scalar(0.0f)}));
  return emit("Concat", parts, {attr_int("axis", 1)}, out_name(id));
}

void Translator::translate(int id) {
  const Node& n = node(id);
  const std::string op = n.op, out = out_name(id);
  auto in = [&](int i) { return value(input_id(id, i)); };
  auto unary = [&](const char* onnx_op) { return emit(onnx_op, {in(0)}, {}, out); };
  auto binary = [&](const char* onnx_op) { return emit(onnx_op, {in(0), in(1)}, {}, out); };
  std::string y;
  if (op == "param" || op == "constant" || op == "leaf") {
    y = leaf(id);
    if (output_name_.count(id)) y = emit("Identity", {y}, {}, out);
  } else if (op == "linear") {  // x [.., K] W [N, K] (b [N]) -> x W^T + b
    y = emit("MatMul", {in(0), transposed(in(1))}, {}, n.n_in == 3 ? "" : out);
    if (n.n_in == 3) y = emit("Add", {y, in(2)}, {}, out);
  } else if (op == "matmul") {  // iarg[5] = transpose_b
    const int nd = shape(input_id(id, 1)).ndim();
    std::vector<int64_t> perm;
    for (int i = 0; i < nd; ++i) perm.push_back(i);
    std::swap(perm[nd - 1], perm[nd - 2]);
    const std::string b = n.iarg[5] ? emit("Transpose", {in(1)}, {attr_ints("perm", perm)}) : in(1);
    y = emit("MatMul", {in(0), b}, {}, out);
  } else if (op == "add") y = binary("Add");
  else if (op == "sub") y = binary("Sub");
  else if (op == "mul") y = binary("Mul");
  else if (op == "div") y = binary("Div");
  else if (op == "scale") y = emit("Mul", {in(0), scalar(float(n.farg[0]))}, {}, out);
  else if (op == "add_scalar") y = emit("Add", {in(0), scalar(float(n.farg[0]))}, {}, out);
  else if (op == "relu") y = unary("Relu");
  else if (op == "exp") y = unary("Exp");
  else if (op == "log") y = unary("Log");
  else if (op == "sigmoid") y = unary("Sigmoid");
  else if (op == "tanh") y = unary("Tanh");
  else if (op == "silu") y = emit("Mul", {in(0), emit("Sigmoid", {in(0)})}, {}, out);
  else if (op == "gelu_erf") {  // 0.5 x (1 + erf(x / sqrt 2))
    const std::string e = emit("Erf", {emit("Mul", {in(0), scalar(0.7071067811865476f)})});
    y = emit("Mul", {emit("Mul", {in(0), scalar(0.5f)}), emit("Add", {e, scalar(1.0f)})}, {}, out);
  } else if (op == "gelu_tanh") {  // 0.5 x (1 + tanh(sqrt(2 / pi) (x + 0.044715 x^3)))
    const std::string x = in(0), x3 = emit("Mul", {emit("Mul", {x, x}), x});
    const std::string u = emit("Mul", {emit("Add", {x, emit("Mul", {x3, scalar(0.044715f)})}), scalar(0.7978845608028654f)});
    y = emit("Mul", {emit("Mul", {x, scalar(0.5f)}), emit("Add", {emit("Tanh", {u}), scalar(1.0f)})}, {}, out);
  } else if (op == "sum" || op == "mean") {
    const int64_t axis = n.iarg[0];
    const bool keep = shape(id).ndim() == shape(input_id(id, 0)).ndim();
    y = op == "sum" ? emit("ReduceSum", {in(0), ints({axis})}, {attr_int("keepdims", keep)}, out)
                    : emit("ReduceMean", {in(0)}, {attr_ints("axes", {axis}), attr_int("keepdims", keep)}, out);
  } else if (op == "softmax") y = emit("Softmax", {in(0)}, {attr_int("axis", n.iarg[0])}, out);
  else if (op == "reshape") y = emit("Reshape", {in(0), shape_tensor(id)}, {}, out);
  else if (op == "permute") {
    std::vector<int64_t> perm(n.iarg.begin(), n.iarg.begin() + shape(id).ndim());
    y = emit("Transpose", {in(0)}, {attr_ints("perm", perm)}, out);
  } else if (op == "concat") {
    std::vector<std::string> ins;
    for (int i = 0; i < n.n_in; ++i) ins.push_back(in(i));
    y = emit("Concat", ins, {attr_int("axis", n.iarg[0])}, out);
  } else if (op == "slice") {
    const int64_t axis = n.iarg[0], start = n.iarg[1], len = shape(id)[int(axis)];
    TDDM_CHECK(!dim(id, int(axis)).dynamic(), "onnx: node ", id, ": a slice along a dynamic axis");
    y = emit("Slice", {in(0), ints({start}), ints({start + len}), ints({axis})}, {}, out);
  } else if (op == "masked_fill") {
    const std::string hit = emit("Not", {emit("Equal", {mask_of(n.saved[0]), scalar(0.0f)})});
    y = emit("Where", {hit, scalar(float(n.farg[0])), in(0)}, {}, out);
  } else if (op == "layernorm") {  // gamma, beta optional (iarg[0], iarg[1])
    const int64_t D = last(shape(id));
    int next = 1;
    const std::string gamma = n.iarg[0] ? in(next++) : filled(D, 1.0f);
    const std::string beta = n.iarg[1] ? in(next++) : filled(D, 0.0f);
    y = emit("LayerNormalization", {in(0), gamma, beta}, {attr_int("axis", -1), attr_float("epsilon", float(n.farg[0]))}, out);
  } else if (op == "modulate" || op == "layernorm_modulate") {
    y = emit("Identity", {modulated(id, in(0), input_id(id, 1), input_id(id, 2), op == "layernorm_modulate")}, {}, out);
  } else if (op == "gated_residual") {  // x + gate y, gate [R, P, D] over token groups
    const ag::Shape& xs = shape(id);
    const int64_t S = xs[1], D = xs[2], P = shape(input_id(id, 1))[1];
    std::string gate = in(1), v = in(2);
    if (P > 1) v = emit("Reshape", {v, ints({-1, P, S / P, D})}), gate = emit("Unsqueeze", {gate, ints({2})});
    std::string gy = emit("Mul", {gate, v});
    if (P > 1) gy = emit("Reshape", {gy, ints({-1, S, D})});
    y = emit("Add", {in(0), gy}, {}, out);
  } else if (op == "attention") y = attention(id);
  else if (op == "nonzero_any") {  // any(x != 0) over the trailing axes from first_axis
    std::vector<int64_t> axes;
    for (int a = int(n.iarg[0]); a < shape(input_id(id, 0)).ndim(); ++a) axes.push_back(a);
    const std::string nz = emit("Cast", {emit("Not", {emit("Equal", {in(0), scalar(0.0f)})})}, {attr_int("to", int64_t(DType::Float))});
    y = emit("ReduceMax", {nz}, {attr_ints("axes", axes), attr_int("keepdims", 0)}, out);
  } else if (op == "heading_unit") y = emit("Identity", {heading_unit(in(0))}, {}, out);
  else if (op == "timestep_embedding") y = timestep_embedding(id);
  else ::tddm::fail("onnx: node ", id, " ('", op, "', ", shape(id).str(), ") has no ONNX form: ",
                    op == "gather" || op == "scatter_rows" ? "host-selected rows (use the dense encoder path)" : "not an inference op");
  value_name_[id] = y;
}

}  // namespace tddm::onnx::detail
