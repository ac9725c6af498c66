#include "util/config.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <vector>

#include "util/error.h"

namespace tddm {

namespace {

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1] ? 1 : 0)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string nearest_key(const std::string& key, const json& schema) {
  std::string best;
  size_t best_d = 1000;
  for (auto it = schema.begin(); it != schema.end(); ++it) {
    size_t d = edit_distance(key, it.key());
    if (d < best_d) best_d = d, best = it.key();
  }
  return best_d <= std::max<size_t>(2, key.size() / 3) ? best : "";
}

const char* type_name(const json& v) {
  if (v.is_boolean()) return "a boolean";
  if (v.is_number_integer()) return "an integer";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "a list";
  if (v.is_object()) return "an object";
  return "null";
}

bool compatible(const json& value, const json& schema) {
  if (schema.is_null()) return true;
  if (schema.is_number_float()) return value.is_number();
  if (schema.is_number_integer()) return value.is_number_integer();
  if (schema.is_boolean()) return value.is_boolean();
  if (schema.is_string()) return value.is_string();
  if (schema.is_array()) return value.is_array();
  if (schema.is_object()) return value.is_object();
  return false;
}

// A config's objects may not repeat a key (JSON parsers keep the last silently, so a typo-free
// duplicate overrides without a word) nor nest deeper than kMaxConfigDepth (a hostile file 100 000
// levels deep exhausted the stack).
constexpr int kMaxConfigDepth = 64;

json::parser_callback_t strict_keys_and_depth(const std::string& path) {
  auto keys = std::make_shared<std::vector<std::set<std::string>>>();
  return [path, keys](int depth, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        if (depth >= kMaxConfigDepth) fail(path, ": nested deeper than ", kMaxConfigDepth, " levels");
        if (event == json::parse_event_t::object_start) keys->emplace_back();
        break;
      case json::parse_event_t::object_end:
        keys->pop_back();
        break;
      case json::parse_event_t::key: {
        const std::string k = parsed.get<std::string>();
        if (!keys->back().insert(k).second) fail(path, ": key '", k, "' appears twice in one object");
        break;
      }
      default:
        break;
    }
    return true;
  };
}

json load_rec(const std::string& path, int depth, const std::function<void(json&, const std::string&)>& per_file) {
  if (depth > 16) fail(path, ": include nesting deeper than 16 (a cycle?)");
  // A config is a regular file: a FIFO, a device or /dev/stdin named by an include would block or
  // read without end.
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    fail(path, ": not a regular file (a config must be one)");
  std::ifstream in(path);
  if (!in) fail(path, ": cannot open config file");
  json doc;
  try {
    doc = json::parse(in, strict_keys_and_depth(path), true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {  // parse errors, and numbers beyond double (out_of_range)
    fail(path, ": invalid JSON: ", e.what());
  }
  if (!doc.is_object()) fail(path, ": a config file must hold a JSON object");
  if (per_file) per_file(doc, path);
  if (!doc.contains("include")) return doc;
  json includes = doc["include"];
  doc.erase("include");
  if (includes.is_string()) includes = json::array({includes});
  if (!includes.is_array()) fail(path, ": key 'include' must be a path or a list of paths");
  json merged = json::object();
  const auto dir = std::filesystem::path(path).parent_path();
  for (const auto& inc : includes) {
    if (!inc.is_string()) fail(path, ": key 'include' must hold paths");
    auto p = std::filesystem::path(inc.get<std::string>());
    if (p.is_relative()) p = dir / p;
    merge_into(merged, load_rec(p.string(), depth + 1, per_file));
  }
  merge_into(merged, doc);
  return merged;
}

}  // namespace

json load_json_file(const std::string& path) { return load_rec(path, 0, {}); }

json parse_json_line(const std::string& line, const std::string& path, int64_t number) {
  try {
    return json::parse(line);
  } catch (const json::exception& e) {  // parse errors, and numbers beyond double (out_of_range)
    fail(path, ": line ", number, " is not JSON (", e.what(), ")");
  }
}

json load_json_file(const std::string& path, const std::function<void(json&, const std::string&)>& per_file) {
  return load_rec(path, 0, per_file);
}

void merge_into(json& base, const json& overlay) {
  if (!base.is_object() || !overlay.is_object()) {
    base = overlay;
    return;
  }
  for (auto it = overlay.begin(); it != overlay.end(); ++it) {
    if (base.contains(it.key()) && base[it.key()].is_object() && it.value().is_object())
      merge_into(base[it.key()], it.value());
    else
      base[it.key()] = it.value();
  }
}

void apply_override(json& config, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) fail("override '", assignment, "': expected key=value");
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  json value;
  try {
    value = json::parse(text);
  } catch (const json::parse_error&) {
    value = text;
  } catch (const json::exception& e) {  // a number beyond double: an error, not a string
    fail("override '", assignment, "': ", e.what());
  }
  json* node = &config;
  std::stringstream parts(key);
  std::string part;
  std::vector<std::string> path;
  while (std::getline(parts, part, '.')) path.push_back(part);
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (!node->is_object()) fail("override '", assignment, "': '", path[i], "' is inside a value that is not an object");
    node = &(*node)[path[i]];
    if (node->is_null()) *node = json::object();
  }
  (*node)[path.back()] = value;
}

void apply_overrides(json& config, const std::vector<std::string>& assignments) {
  for (const auto& a : assignments) apply_override(config, a);
}

void check_keys(const json& value, const json& schema, const std::string& what, const std::string& prefix) {
  if (!value.is_object()) return;
  for (auto it = value.begin(); it != value.end(); ++it) {
    const std::string full = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (!schema.is_object() || !schema.contains(it.key())) {
      std::string hint = schema.is_object() ? nearest_key(it.key(), schema) : "";
      fail(what, ": unknown key '", full, "'",
           hint.empty() ? "" : cat(" (did you mean '", prefix.empty() ? hint : prefix + "." + hint, "'?)"));
    }
    const json& s = schema[it.key()];
    if (!compatible(it.value(), s))
      fail(what, ": key '", full, "' must be ", type_name(s), ", got ", type_name(it.value()));
    if (s.is_object()) check_keys(it.value(), s, what, full);
  }
}

json resolve_config(const json& defaults, const json& user, const std::string& what) {
  check_keys(user, defaults, what);
  json out = defaults;
  merge_into(out, user);
  return out;
}

template <class T>
T get(const json& config, const std::string& dotted_key, const std::string& what) {
  const json* node = &config;
  std::stringstream parts(dotted_key);
  std::string part;
  while (std::getline(parts, part, '.')) {
    if (!node->is_object() || !node->contains(part)) fail(what, ": missing key '", dotted_key, "'");
    node = &(*node)[part];
  }
  try {
    return node->get<T>();
  } catch (const json::exception&) {
    fail(what, ": key '", dotted_key, "' has the wrong type (", type_name(*node), ")");
  }
}

template int get<int>(const json&, const std::string&, const std::string&);
template int64_t get<int64_t>(const json&, const std::string&, const std::string&);
template uint64_t get<uint64_t>(const json&, const std::string&, const std::string&);
template double get<double>(const json&, const std::string&, const std::string&);
template float get<float>(const json&, const std::string&, const std::string&);
template bool get<bool>(const json&, const std::string&, const std::string&);
template std::string get<std::string>(const json&, const std::string&, const std::string&);
template std::vector<int> get<std::vector<int>>(const json&, const std::string&, const std::string&);
template std::vector<double> get<std::vector<double>>(const json&, const std::string&, const std::string&);
template std::vector<std::string> get<std::vector<std::string>>(const json&, const std::string&, const std::string&);

}  // namespace tddm
