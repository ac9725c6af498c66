#include "infer/onnx_graph.h"

#include "infer/onnx_translator.h"

namespace tddm::onnx {

GraphDef graph_from_traces(const std::string& name, const std::vector<Symbol>& symbols, const Trace& base,
                           const std::vector<Trace>& variants, const std::map<const float*, std::string>& params) {
  return detail::Translator(symbols, base, variants, params).run(name);
}

}  // namespace tddm::onnx
