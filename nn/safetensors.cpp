#include "nn/safetensors.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "util/error.h"
#include "util/files.h"

namespace tddm::nn {

namespace {

std::string shape_text(const std::vector<int64_t>& s) {
  std::string t = "[";
  for (size_t i = 0; i < s.size(); ++i) t += (i ? ", " : "") + std::to_string(s[i]);
  return t + "]";
}

// Reads the 8-byte length and the JSON header; leaves `in` at the start of the data.
json read_header(const std::string& path, std::ifstream& in, uint64_t& data_start, uint64_t& file_size) {
  in.open(path, std::ios::binary | std::ios::ate);
  if (!in) fail(path, ": cannot open weights file");
  file_size = uint64_t(in.tellg());
  in.seekg(0);
  uint8_t len_bytes[8];
  if (file_size < 8 || !in.read(reinterpret_cast<char*>(len_bytes), 8)) fail(path, ": not a safetensors file (too short)");
  uint64_t len = 0;
  for (int i = 7; i >= 0; --i) len = (len << 8) | len_bytes[i];
  if (len == 0 || len > 100'000'000 || 8 + len > file_size) fail(path, ": not a safetensors file (bad header length ", len, ")");
  std::string text(len, '\0');
  in.read(text.data(), std::streamsize(len));
  data_start = 8 + len;
  json header;
  try {
    header = json::parse(text);
  } catch (const json::exception& e) {  // parse errors, and numbers beyond double (out_of_range)
    fail(path, ": corrupt safetensors header: ", e.what());
  }
  // Every reader looks keys up in it: a header of another JSON type (`0`) is corrupt, not a crash.
  if (!header.is_object()) fail(path, ": corrupt safetensors header (not a JSON object)");
  if (header.contains("__metadata__") && !header["__metadata__"].is_object())
    fail(path, ": corrupt safetensors header ('__metadata__' is not a JSON object)");
  return header;
}

// The header's tensor entries must tile the data section: each [begin, end) inside it, none
// overlapping another, no bytes unclaimed (as the format requires). Overlapping entries would let one
// stored tensor be read as two parameters.
void check_layout(const std::string& path, const json& header, uint64_t data_bytes) {  // header: read_header's object
  std::vector<std::pair<std::pair<uint64_t, uint64_t>, std::string>> spans;
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__") continue;
    const json& t = it.value();
    const bool ok = t.is_object() && t.contains("dtype") && t["dtype"].is_string() && t.contains("shape") &&
                    t["shape"].is_array() && t.contains("data_offsets") && t["data_offsets"].is_array() &&
                    t["data_offsets"].size() == 2 && t["data_offsets"][0].is_number_unsigned() &&
                    t["data_offsets"][1].is_number_unsigned();
    if (!ok) fail(path, ": tensor '", it.key(), "' needs dtype, shape and two unsigned data_offsets");
    for (const json& d : t["shape"])
      if (!d.is_number_unsigned()) fail(path, ": tensor '", it.key(), "' has a shape entry that is not a non-negative integer");
    const uint64_t begin = t["data_offsets"][0], end = t["data_offsets"][1];
    if (begin > end || end > data_bytes)
      fail(path, ": tensor '", it.key(), "' has data offsets [", begin, ", ", end, ") outside the ", data_bytes,
           "-byte data section (file truncated?)");
    spans.push_back({{begin, end}, it.key()});
  }
  std::sort(spans.begin(), spans.end());
  uint64_t covered = 0;
  for (size_t i = 0; i < spans.size(); ++i) {
    const auto& [range, name] = spans[i];
    if (range.first < covered) fail(path, ": tensors '", spans[i - 1].second, "' and '", name, "' overlap in the data section");
    if (range.first > covered) fail(path, ": ", range.first - covered, " bytes before tensor '", name, "' belong to no tensor");
    covered = range.second;
  }
  if (covered != data_bytes) fail(path, ": ", data_bytes - covered, " bytes at the end of the data section belong to no tensor");
}

}  // namespace

void save_safetensors(const std::string& path, const ag::ParameterStore<float>& store, const json& metadata,
                      const std::vector<float>* values) {
  const std::vector<float>& src = values ? *values : store.values();
  TDDM_CHECK(int64_t(src.size()) == store.numel(), path, ": ", src.size(), " values for ", store.numel(), " parameters");
  json header = json::object();
  json meta = json::object();
  for (auto it = metadata.begin(); it != metadata.end(); ++it)
    meta[it.key()] = it.value().is_string() ? it.value().get<std::string>() : it.value().dump();
  header["__metadata__"] = meta;
  for (const auto& e : store.entries()) {
    const int64_t begin = e.offset * 4, end = (e.offset + e.shape.numel()) * 4;
    header[e.name] = {{"dtype", "F32"}, {"shape", e.shape.vec()}, {"data_offsets", {begin, end}}};
  }
  std::string text = header.dump();
  while ((8 + text.size()) % 8) text += ' ';  // keep the data 8-byte aligned
  AtomicPath out(path);
  {
    std::ofstream f(out.temp(), std::ios::binary);
    if (!f) fail(path, ": cannot write");
    uint64_t len = text.size();
    uint8_t len_bytes[8];
    for (int i = 0; i < 8; ++i) len_bytes[i] = uint8_t(len >> (8 * i));
    f.write(reinterpret_cast<const char*>(len_bytes), 8);
    f.write(text.data(), std::streamsize(text.size()));
    static_assert(sizeof(float) == 4, "float32 expected");
    f.write(reinterpret_cast<const char*>(src.data()), std::streamsize(src.size() * 4));  // little-endian host
    if (!f) fail(path, ": write failed");
  }
  out.commit();
}

bool under_any(const std::string& name, const std::vector<std::string>& prefixes) {
  return std::any_of(prefixes.begin(), prefixes.end(), [&](const std::string& p) { return name.starts_with(p); });
}

json load_safetensors(const std::string& path, ag::ParameterStore<float>& store, std::vector<float>* values,
                      std::vector<std::string>* missing, const std::vector<std::string>* only) {
  if (only) {
    for (const auto& p : *only)
      TDDM_CHECK(std::any_of(store.entries().begin(), store.entries().end(), [&](const auto& e) { return e.name.starts_with(p); }),
                 path, ": the prefix '", p, "' names no parameter of this model");
  }
  const auto wanted = [&](const std::string& name) { return !only || under_any(name, *only); };
  std::ifstream in;
  uint64_t data_start = 0, file_size = 0;
  json header = read_header(path, in, data_start, file_size);
  check_layout(path, header, file_size - data_start);
  std::vector<float>& dst = values ? *values : store.values();
  dst.resize(size_t(store.numel()));
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__" || !wanted(it.key())) continue;
    if (!store.find(it.key()).valid()) fail(path, ": tensor '", it.key(), "' is not a parameter of this model");
  }
  for (const auto& e : store.entries()) {
    if (!wanted(e.name)) {
      if (missing) missing->push_back(e.name);
      continue;
    }
    if (!header.contains(e.name) && missing && !only) {
      missing->push_back(e.name);
      continue;
    }
    if (!header.contains(e.name)) fail(path, ": tensor '", e.name, "' missing");
    const json& t = header[e.name];
    const std::string dtype = t.value("dtype", "");
    if (dtype != "F32") fail(path, ": tensor '", e.name, "' has dtype ", dtype, ", expected F32");
    const auto shape = t.at("shape").get<std::vector<int64_t>>();
    if (shape != e.shape.vec())
      fail(path, ": tensor '", e.name, "' has shape ", shape_text(shape), ", expected ", e.shape.str());
    const auto off = t.at("data_offsets").get<std::vector<uint64_t>>();
    if (off.size() != 2 || off[1] - off[0] != uint64_t(e.shape.numel()) * 4 || data_start + off[1] > file_size)
      fail(path, ": tensor '", e.name, "' has bad data offsets (file truncated?)");
    in.seekg(std::streamoff(data_start + off[0]));
    if (!in.read(reinterpret_cast<char*>(dst.data() + e.offset), std::streamsize(off[1] - off[0])))
      fail(path, ": tensor '", e.name, "': read failed");
    for (int64_t i = 0; i < e.shape.numel(); ++i)
      if (!std::isfinite(dst[size_t(e.offset + i)]))
        fail(path, ": tensor '", e.name, "' holds ", dst[size_t(e.offset + i)], " at element ", i, " (weights must be finite)");
  }
  json meta = header.value("__metadata__", json::object());
  return meta;
}

json read_safetensors_metadata(const std::string& path) {
  std::ifstream in;
  uint64_t data_start = 0, file_size = 0;
  return read_header(path, in, data_start, file_size).value("__metadata__", json::object());
}

}  // namespace tddm::nn
