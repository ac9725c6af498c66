#include "infer/onnx_proto.h"

#include <cstring>

namespace tddm::onnx {

namespace {

// Protobuf's wire format: each field is a key (field number << 3 | wire type) and a payload; wire
// type 0 = varint, 2 = length-delimited bytes, 5 = 4-byte little-endian (float).
class Writer {
 public:
  void varint(uint64_t v) {
    while (v >= 0x80) {
      out_.push_back(char((v & 0x7f) | 0x80));
      v >>= 7;
    }
    out_.push_back(char(v));
  }
  void key(int field, int wire) { varint(uint64_t(field) << 3 | uint64_t(wire)); }
  void int_field(int field, int64_t v) { key(field, 0), varint(uint64_t(v)); }  // negatives: 10 bytes, as protobuf
  void float_field(int field, float v) {
    key(field, 5);
    char b[4];
    std::memcpy(b, &v, 4);  // the machines we build on are little-endian, as the format is
    out_.append(b, 4);
  }
  void bytes_field(int field, const std::string& s) { key(field, 2), varint(s.size()), out_ += s; }
  void message_field(int field, const Writer& w) { bytes_field(field, w.out_); }
  const std::string& bytes() const { return out_; }

 private:
  std::string out_;
};

Writer tensor_proto(const TensorData& t) {  // TensorProto
  Writer w;
  for (int64_t d : t.dims) w.int_field(1, d);
  w.int_field(2, int32_t(t.type));
  w.bytes_field(8, t.name);
  w.bytes_field(9, t.raw);
  return w;
}

Writer attribute_proto(const Attribute& a) {  // AttributeProto
  Writer w;
  w.bytes_field(1, a.name);
  switch (a.kind) {
    case Attribute::Float: w.float_field(2, a.f); break;
    case Attribute::Int: w.int_field(3, a.i); break;
    case Attribute::String: w.bytes_field(4, a.s); break;
    case Attribute::Tensor: w.message_field(5, tensor_proto(a.t)); break;
    case Attribute::Floats:
      for (float f : a.floats) w.float_field(7, f);
      break;
    case Attribute::Ints:
      for (int64_t i : a.ints) w.int_field(8, i);
      break;
  }
  w.int_field(20, int32_t(a.kind));
  return w;
}

Writer node_proto(const NodeDef& n) {  // NodeProto
  Writer w;
  for (const auto& s : n.inputs) w.bytes_field(1, s);
  for (const auto& s : n.outputs) w.bytes_field(2, s);
  w.bytes_field(3, n.name);
  w.bytes_field(4, n.op_type);
  for (const auto& a : n.attributes) w.message_field(5, attribute_proto(a));
  return w;
}

Writer value_info_proto(const ValueInfo& v) {  // ValueInfoProto { name, TypeProto { Tensor { elem_type, shape } } }
  Writer shape;
  for (const auto& d : v.dims) {
    Writer dim;
    if (std::holds_alternative<int64_t>(d)) dim.int_field(1, std::get<int64_t>(d));
    else dim.bytes_field(2, std::get<std::string>(d));
    shape.message_field(1, dim);
  }
  Writer tensor;
  tensor.int_field(1, int32_t(v.type));
  tensor.message_field(2, shape);
  Writer type;
  type.message_field(1, tensor);
  Writer w;
  w.bytes_field(1, v.name);
  w.message_field(2, type);
  return w;
}

}  // namespace

TensorData float_tensor(const std::string& name, std::vector<int64_t> dims, const float* values) {
  int64_t n = 1;
  for (int64_t d : dims) n *= d;
  TensorData t{name, DType::Float, std::move(dims), std::string(size_t(n) * 4, '\0')};
  std::memcpy(t.raw.data(), values, size_t(n) * 4);
  return t;
}

TensorData int64_tensor(const std::string& name, const std::vector<int64_t>& values) {
  TensorData t{name, DType::Int64, {int64_t(values.size())}, std::string(values.size() * 8, '\0')};
  std::memcpy(t.raw.data(), values.data(), values.size() * 8);
  return t;
}

Attribute attr_int(const std::string& name, int64_t v) {
  Attribute a;
  a.name = name, a.kind = Attribute::Int;
  a.i = v;
  return a;
}
Attribute attr_float(const std::string& name, float v) {
  Attribute a;
  a.name = name, a.kind = Attribute::Float;
  a.f = v;
  return a;
}
Attribute attr_string(const std::string& name, const std::string& v) {
  Attribute a;
  a.name = name, a.kind = Attribute::String;
  a.s = v;
  return a;
}
Attribute attr_ints(const std::string& name, std::vector<int64_t> v) {
  Attribute a;
  a.name = name, a.kind = Attribute::Ints;
  a.ints = std::move(v);
  return a;
}
Attribute attr_tensor(const std::string& name, TensorData t) {
  Attribute a;
  a.name = name, a.kind = Attribute::Tensor;
  a.t = std::move(t);
  return a;
}

std::string serialize(const ModelDef& m) {
  Writer graph;  // GraphProto
  for (const auto& n : m.graph.nodes) graph.message_field(1, node_proto(n));
  graph.bytes_field(2, m.graph.name);
  for (const auto& t : m.graph.initializers) graph.message_field(5, tensor_proto(t));
  for (const auto& v : m.graph.inputs) graph.message_field(11, value_info_proto(v));
  for (const auto& v : m.graph.outputs) graph.message_field(12, value_info_proto(v));
  Writer model;  // ModelProto
  model.int_field(1, m.ir_version);
  model.bytes_field(2, m.producer);
  model.bytes_field(3, m.producer_version);
  if (!m.doc.empty()) model.bytes_field(6, m.doc);
  model.message_field(7, graph);
  Writer opset;  // OperatorSetIdProto: the default domain ""
  opset.bytes_field(1, "");
  opset.int_field(2, m.opset);
  model.message_field(8, opset);
  for (const auto& [k, v] : m.metadata) {
    Writer e;
    e.bytes_field(1, k);
    e.bytes_field(2, v);
    model.message_field(14, e);
  }
  return model.bytes();
}

}  // namespace tddm::onnx
