// Weights on disk in the safetensors format: 8-byte little-endian header length, a JSON header
// (name -> dtype, shape, data_offsets; "__metadata__" -> string values), then raw little-endian
// float32 data. Loading checks names, shapes and dtypes against the model and names the first
// mismatch.
#pragma once
#include <string>
#include <vector>

#include "autograd/parameters.h"
#include "util/config.h"

namespace tddm::nn {

// The model folder's config.json "format_version" (written by train/export.h, checked by
// infer/model_folder.h); raised whenever a change makes older folders plan differently or fail to
// load (the committed models/ folders are loaded by a test, so such a change is seen).
constexpr int kModelFolderVersion = 1;

// Writes the store's parameters (or `values`, e.g. the EMA copy, laid out like the store) atomically.
// metadata: string values only (safetensors' rule); the model config goes in as metadata["config"].
void save_safetensors(const std::string& path, const ag::ParameterStore<float>& store, const json& metadata,
                      const std::vector<float>* values = nullptr);

// Loads into the store (or into `values`, laid out like it); every tensor must match by name, shape
// and dtype, with nothing missing or extra. Returns the metadata. With `missing` given, parameters the
// file lacks are listed there and keep their values instead of failing (fine-tuning a grown model).
// With `only` given (name prefixes, each naming at least one parameter), only the parameters under
// them are loaded, and they must all be in the file; the rest keep their values and the file's other
// tensors are ignored (a decoder trained afresh on a pretrained encoder).
json load_safetensors(const std::string& path, ag::ParameterStore<float>& store, std::vector<float>* values = nullptr,
                      std::vector<std::string>* missing = nullptr, const std::vector<std::string>* only = nullptr);

// Whether `name` lies under one of the prefixes.
bool under_any(const std::string& name, const std::vector<std::string>& prefixes);

// The header's "__metadata__" only (cheap: reads the header).
json read_safetensors_metadata(const std::string& path);

}  // namespace tddm::nn
