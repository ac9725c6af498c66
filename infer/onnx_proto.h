// The part of the ONNX format (onnx/onnx.proto, IR version 8, opset 17) that the export writes: a
// model of one graph with nodes, initializers and typed inputs and outputs, serialized to protobuf's
// wire format by hand (a few varints and length-delimited fields; no protobuf library needed).
#pragma once
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace tddm::onnx {

enum class DType : int32_t { Float = 1, Int64 = 7, Bool = 9 };

struct TensorData {
  std::string name;
  DType type = DType::Float;
  std::vector<int64_t> dims;
  std::string raw;  // little-endian element bytes
};
TensorData float_tensor(const std::string& name, std::vector<int64_t> dims, const float* values);
TensorData int64_tensor(const std::string& name, const std::vector<int64_t>& values);  // 1-D

struct Attribute {
  enum Kind : int32_t { Float = 1, Int = 2, String = 3, Tensor = 4, Floats = 6, Ints = 7 };
  std::string name;
  Kind kind = Int;
  float f = 0;
  int64_t i = 0;
  std::string s;
  TensorData t;
  std::vector<int64_t> ints;
  std::vector<float> floats;
};
Attribute attr_int(const std::string& name, int64_t v);
Attribute attr_float(const std::string& name, float v);
Attribute attr_string(const std::string& name, const std::string& v);
Attribute attr_ints(const std::string& name, std::vector<int64_t> v);
Attribute attr_tensor(const std::string& name, TensorData t);

struct NodeDef {
  std::string op_type, name;
  std::vector<std::string> inputs, outputs;
  std::vector<Attribute> attributes;
};

// A graph input or output: element type and dims, each fixed (a number) or named (dynamic).
struct ValueInfo {
  std::string name;
  DType type = DType::Float;
  std::vector<std::variant<int64_t, std::string>> dims;
};

struct GraphDef {
  std::string name;
  std::vector<NodeDef> nodes;
  std::vector<TensorData> initializers;
  std::vector<ValueInfo> inputs, outputs;
};

struct ModelDef {
  GraphDef graph;
  int64_t ir_version = 8, opset = 17;
  std::string producer = "tddm", producer_version;
  std::string doc;
  std::vector<std::pair<std::string, std::string>> metadata;
};

// The ModelProto bytes.
std::string serialize(const ModelDef& model);

}  // namespace tddm::onnx
