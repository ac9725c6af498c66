// JSON configuration: files with "include", command-line overrides (key.sub=value), and checking
// against a defaults document so that unknown or misspelled keys and wrong types are errors that name
// the key (and suggest the nearest known one).
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace tddm {

using json = nlohmann::json;

// Reads a JSON file; a top-level "include" (a path or a list of paths, relative to this file) is read
// first and this file's keys are merged over it. Errors name the file (and the line for parse errors).
json load_json_file(const std::string& path);
// The same, with per_file(doc, its path) applied to each file's own keys before they are merged (so
// that paths inside a file can be resolved relative to it).
json load_json_file(const std::string& path, const std::function<void(json&, const std::string&)>& per_file);

// One line of a JSON-lines file (metrics.jsonl): a bad line is an error naming the file and line.
json parse_json_line(const std::string& line, const std::string& path, int64_t number);

// Parses "a.b.c=value": value is read as JSON when it parses (numbers, true, [1,2]), else as a string.
void apply_override(json& config, const std::string& assignment);
void apply_overrides(json& config, const std::vector<std::string>& assignments);

// Recursively merges overlay onto base (objects merge key by key; everything else replaces).
void merge_into(json& base, const json& overlay);

// Every key of value must exist in schema with a compatible type (integers may stand for floats;
// a null in the schema accepts anything). Throws "<what>: unknown key 'x.y' (did you mean 'x.z'?)".
void check_keys(const json& value, const json& schema, const std::string& what, const std::string& prefix = "");

// defaults merged with user after check_keys(user, defaults).
json resolve_config(const json& defaults, const json& user, const std::string& what);

// Typed access naming the key on failure ("model.json: key 'decoder.depth' must be an integer").
template <class T>
T get(const json& config, const std::string& dotted_key, const std::string& what);

}  // namespace tddm
