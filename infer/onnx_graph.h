// ONNX graphs from the engine's own tape. A forward pass run on a tape is the graph: its nodes in
// topological order, each with its op, inputs and attributes. The translator walks the nodes that
// reach the named outputs and writes each as standard ONNX ops (opset 17), so the exported graph is
// the engine's computation and not a second hand-written model.
//
// Sizes that vary at run time (batch, anchors) are found by tracing the same forward at other sizes:
// one variant trace per symbol, where only that symbol's value changes. A dimension that changes with
// a symbol is written as a product of the symbols' run-time values (read from the inputs' shapes), so
// the graph has dynamic axes. A constant whose shape depends on a symbol, or a node whose op has no
// ONNX form here (gather / scatter_rows: host-selected rows), is an error naming the node.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "autograd/tape.h"
#include "infer/onnx_proto.h"

namespace tddm::onnx {

struct Trace {
  const ag::Tape<float>* tape = nullptr;
  std::vector<std::pair<std::string, int>> inputs;   // graph input name, node id (a constant leaf)
  std::vector<std::pair<std::string, int>> outputs;  // graph output name, node id
  std::vector<int64_t> symbol_values;                // the value of each symbol in this trace
};

struct Symbol {
  std::string name;   // the dim_param of the inputs' and outputs' dynamic axes
  std::string input;  // read at run time from this input's shape ...
  int axis = 0;       // ... at this axis
};

// The graph of base's outputs. variants[k] is the same forward traced with symbol k changed (and only
// it). params: parameter data pointer -> name (initializers keep the safetensors names).
GraphDef graph_from_traces(const std::string& name, const std::vector<Symbol>& symbols, const Trace& base,
                           const std::vector<Trace>& variants, const std::map<const float*, std::string>& params);

}  // namespace tddm::onnx
