// The tape-to-ONNX translator (infer/onnx_graph.h): the dynamic axes it finds by comparing traces, the
// ops it writes, the graphs it refuses (host-selected rows, a constant that grows with the batch, a
// structure that changes with the sizes), and the protobuf bytes it serializes. The numbers the
// graphs compute are checked against the engine on ONNX Runtime by tests/infer/test_onnx.py.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <memory>

#include "autograd/ops.h"
#include "infer/onnx_graph.h"
#include "tests/error_of.h"

using namespace tddm;
using ag::Shape;
using V = ag::Var<float>;

namespace {

// A forward traced at batch B: the graph builder returns its output; x [B, 3, 4] is the input.
struct Traced {
  std::unique_ptr<ag::Tape<float>> tape = std::make_unique<ag::Tape<float>>();
  std::vector<std::vector<float>> data;
  onnx::Trace trace;
};

using Builder = std::function<V(ag::Tape<float>&, V x, int64_t B, std::vector<std::vector<float>>& data)>;

std::vector<float> weights(int64_t n) {
  std::vector<float> w(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) w[size_t(i)] = 0.01f * float(i % 7) - 0.02f;
  return w;
}

void trace(Traced& r, int64_t B, const Builder& build) {
  r.data.reserve(16);
  r.data.emplace_back(size_t(B * 12), 0.5f);
  V x = r.tape->constant(ag::Tensor<float>(r.data.back().data(), Shape{B, 3, 4}));
  V y = build(*r.tape, x, B, r.data);
  r.trace = {r.tape.get(), {{"x", x.id()}}, {{"y", y.id()}}, {B}};
}

onnx::GraphDef translate(const Builder& build, const std::map<const float*, std::string>& params = {}) {
  Traced base, more;
  trace(base, 2, build);
  trace(more, 3, build);
  return onnx::graph_from_traces("g", {{"batch", "x", 0}}, base.trace, {more.trace}, params);
}

bool has_op(const onnx::GraphDef& g, const std::string& op) {
  return std::any_of(g.nodes.begin(), g.nodes.end(), [&](const onnx::NodeDef& n) { return n.op_type == op; });
}

}  // namespace

TEST(OnnxGraph, DynamicBatchAxisAndParameterNames) {
  static std::vector<float> W = weights(5 * 4), b = weights(5);
  std::map<const float*, std::string> params = {{W.data(), "fc.weight"}, {b.data(), "fc.bias"}};
  const onnx::GraphDef g = translate(
      [](ag::Tape<float>& tape, V x, int64_t B, auto&) {
        V Wv = tape.constant(ag::Tensor<float>(W.data(), Shape{5, 4})), bv = tape.constant(ag::Tensor<float>(b.data(), Shape{5}));
        V h = ag::gelu(ag::linear(x, Wv, bv));                              // [B, 3, 5]
        return ag::mean(ag::reshape(h, Shape{B * 3, 5}), 1);                // [B * 3]
      },
      params);
  ASSERT_EQ(g.inputs.size(), 1u);
  EXPECT_EQ(std::get<std::string>(g.inputs[0].dims[0]), "batch");
  EXPECT_EQ(std::get<int64_t>(g.inputs[0].dims[1]), 3);
  ASSERT_EQ(g.outputs.size(), 1u);
  EXPECT_EQ(std::get<std::string>(g.outputs[0].dims[0]), "3*batch");  // B * 3: a product of the symbol
  EXPECT_TRUE(has_op(g, "MatMul") && has_op(g, "Tanh") && has_op(g, "ReduceMean") && has_op(g, "Reshape"));
  std::vector<std::string> init;
  for (const auto& t : g.initializers) init.push_back(t.name);
  EXPECT_NE(std::find(init.begin(), init.end(), "fc.weight"), init.end());
  EXPECT_NE(std::find(init.begin(), init.end(), "fc.bias"), init.end());
  // The reshape's target [-1, 5]: one dynamic dim needs no shape arithmetic.
  EXPECT_FALSE(has_op(g, "Shape"));
}

// Two symbols, batch (x's axis 0) and anchors (y's axis 0): a reshape to [B, M * 12] has two dynamic
// dims, so its target is computed from the inputs' shapes at run time.
TEST(OnnxGraph, TwoDynamicDimsAreComputedFromTheInputShapes) {
  auto run = [](Traced& r, int64_t B, int64_t M) {
    r.data.reserve(4);
    r.data.emplace_back(size_t(B * 12), 0.5f);
    V x = r.tape->constant(ag::Tensor<float>(r.data.back().data(), Shape{B, 1, 12}));
    r.data.emplace_back(size_t(M * 12), 0.25f);
    V y = r.tape->constant(ag::Tensor<float>(r.data.back().data(), Shape{M, 12}));
    V z = ag::reshape(ag::add(x, y), Shape{B, M * 12});  // [B, M, 12] -> [B, 12 M]
    r.trace = {r.tape.get(), {{"x", x.id()}, {"y", y.id()}}, {{"z", z.id()}}, {B, M}};
  };
  Traced base, more_b, more_m;
  run(base, 2, 3), run(more_b, 3, 3), run(more_m, 2, 5);
  const onnx::GraphDef g =
      onnx::graph_from_traces("g", {{"batch", "x", 0}, {"anchors", "y", 0}}, base.trace, {more_b.trace, more_m.trace}, {});
  EXPECT_TRUE(has_op(g, "Shape") && has_op(g, "Concat"));
  EXPECT_EQ(std::get<std::string>(g.outputs[0].dims[1]), "12*anchors");
  EXPECT_EQ(std::get<std::string>(g.inputs[1].dims[0]), "anchors");
}

TEST(OnnxGraph, MaskedAttentionBecomesSoftmaxWithTheKeyBias) {
  const onnx::GraphDef g = translate([](ag::Tape<float>&, V x, int64_t, auto&) {
    ag::AttentionOptions opt;
    opt.heads = 2;
    V mask = ag::nonzero_any(x, 2);  // [B, 3], from the input: a node, so the graph can compute it
    return ag::attention(x, x, x, mask.value(), opt);
  });
  EXPECT_TRUE(has_op(g, "Softmax") && has_op(g, "Where") && has_op(g, "Equal") && has_op(g, "ReduceMax"));
}

TEST(OnnxGraph, RefusesHostSelectedRowsAndBatchSizedConstants) {
  const std::string rows = test::error_of([] {
    translate([](ag::Tape<float>&, V x, int64_t B, auto&) {
      std::vector<int64_t> idx(size_t(B), 0);
      return ag::gather(x, 1, idx, 1);
    });
  });
  EXPECT_NE(rows.find("'gather'"), std::string::npos) << rows;
  EXPECT_NE(rows.find("host-selected rows"), std::string::npos) << rows;
  const std::string baked = test::error_of([] {
    translate([](ag::Tape<float>& tape, V x, int64_t B, auto& data) {
      data.emplace_back(size_t(B * 12), 1.0f);  // host data shaped like the batch
      return ag::add(x, tape.constant(ag::Tensor<float>(data.back().data(), Shape{B, 3, 4})));
    });
  });
  EXPECT_NE(baked.find("changes with the batch"), std::string::npos) << baked;
  const std::string shape_dependent = test::error_of([] {
    translate([](ag::Tape<float>&, V x, int64_t B, auto&) { return B == 2 ? ag::relu(x) : ag::tanh(x); });
  });
  EXPECT_NE(shape_dependent.find("in one trace and"), std::string::npos) << shape_dependent;
}

TEST(OnnxProto, SerializesTheModelHeaderAndNegativeIntegers) {
  onnx::ModelDef m;
  m.graph.name = "g";
  m.graph.nodes.push_back({"Slice", "n", {"a"}, {"b"}, {onnx::attr_int("axis", -1)}});
  const std::string bytes = onnx::serialize(m);
  ASSERT_GE(bytes.size(), 4u);
  EXPECT_EQ(uint8_t(bytes[0]), 0x08);  // field 1 (ir_version), varint
  EXPECT_EQ(uint8_t(bytes[1]), 8);
  // -1 as protobuf writes an int64: ten bytes, nine 0xff then 0x01.
  const std::string minus_one = std::string(9, char(0xff)) + char(0x01);
  EXPECT_NE(bytes.find(minus_one), std::string::npos);
  EXPECT_NE(bytes.find("Slice"), std::string::npos);
}
