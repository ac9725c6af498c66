// Reading nuplan-devkit's metric fixtures, the devkit test's comparison and the output in the
// fixture's layout. The metrics themselves are in nuplan_fixture_metrics.cpp.
#include "sim/nuplan_fixture.h"

#include <cmath>
#include <cstring>
#include <filesystem>

#include "util/error.h"
#include "util/files.h"

namespace tddm::sim::nuplan {

using nlohmann::json;

namespace {

// Python's json module writes inf and nan as bare Infinity / NaN, which JSON (and nlohmann) lacks:
// outside strings they become the strings "Infinity", "-Infinity" and "NaN", read back as numbers.
std::string quote_python_constants(const std::string& text) {
  std::string out;
  out.reserve(text.size() + 64);
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) out += text[++i];
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    bool replaced = false;
    for (const char* word : {"-Infinity", "Infinity", "NaN"}) {
      if (text.compare(i, std::strlen(word), word) != 0) continue;
      out += cat('"', word, '"');
      i += std::strlen(word) - 1;
      replaced = true;
      break;
    }
    if (!replaced) out += c;
  }
  return out;
}

std::string key_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : cat(parent, ".", key);
}

// The one-line reader: every access names the file and the full key on failure.
struct Reader {
  const std::string& file;

  const json& field(const json& obj, const std::string& parent, const std::string& key) const {
    TDDM_CHECK(obj.is_object(), file, ": key '", parent.empty() ? "(top level)" : parent, "' must be an object");
    const auto it = obj.find(key);
    TDDM_CHECK(it != obj.end(), file, ": key '", key_path(parent, key), "' is missing");
    return *it;
  }
  double number(const json& v, const std::string& path) const {
    if (v.is_number()) return v.get<double>();
    if (v.is_string()) {
      const std::string s = v.get<std::string>();
      if (s == "Infinity") return INFINITY;
      if (s == "-Infinity") return -INFINITY;
      if (s == "NaN") return NAN;
    }
    fail(file, ": key '", path, "' must be a number");
  }
  int64_t integer(const json& v, const std::string& path) const {
    if (v.is_number_integer()) return v.get<int64_t>();
    TDDM_CHECK(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>(), file, ": key '", path,
               "' must be an integer");
    return int64_t(v.get<double>());
  }
  const json& array(const json& v, const std::string& path, size_t size = 0) const {
    TDDM_CHECK(v.is_array(), file, ": key '", path, "' must be an array");
    TDDM_CHECK(size == 0 || v.size() == size, file, ": key '", path, "' must hold ", size, " values, has ", v.size());
    return v;
  }
  std::vector<double> numbers(const json& obj, const std::string& parent, const std::string& key, size_t size) const {
    const std::string path = key_path(parent, key);
    const json& a = array(field(obj, parent, key), path, size);
    std::vector<double> out;
    for (size_t i = 0; i < a.size(); ++i) out.push_back(number(a[i], cat(path, "[", i, "]")));
    return out;
  }
};

// {"pose": [x, y, heading], "velocity": [vx, vy], "acceleration": [ax, ay], "time_us": t} at the rear axle.
data::EgoState read_ego(const Reader& r, const json& j, const std::string& path, int64_t* time_us) {
  const auto pose = r.numbers(j, path, "pose", 3), v = r.numbers(j, path, "velocity", 2);
  const auto a = r.numbers(j, path, "acceleration", 2);
  *time_us = r.integer(r.field(j, path, "time_us"), key_path(path, "time_us"));
  data::EgoState e;
  e.x = pose[0], e.y = pose[1], e.heading = pose[2];
  e.vx = v[0], e.vy = v[1], e.ax = a[0], e.ay = a[1];
  return e;
}

// The devkit reads vehicles, bicycles and pedestrians only (generic objects are left out): box centre
// pose, size [width, length] (default 0.5 x 0.5), speed along the heading.
std::vector<AgentFrame> read_world(const Reader& r, const json& world, const std::string& path) {
  TDDM_CHECK(world.is_object(), r.file, ": key '", path, "' must be an object");
  std::vector<AgentFrame> out;
  const std::pair<const char*, data::AgentType> labels[] = {{"vehicles", data::AgentType::Vehicle},
                                                            {"bicycles", data::AgentType::Bicycle},
                                                            {"pedestrians", data::AgentType::Pedestrian}};
  for (const auto& [label, type] : labels) {
    if (!world.contains(label)) continue;
    const std::string list_path = key_path(path, label);
    const json& list = r.array(world[label], list_path);
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string p = cat(list_path, "[", i, "]");
      const json& box = r.field(list[i], p, "box");
      const auto pose = r.numbers(box, key_path(p, "box"), "pose", 3);
      const auto size = box.contains("size") ? r.numbers(box, key_path(p, "box"), "size", 2) : std::vector<double>{0.5, 0.5};
      const double speed = std::abs(r.number(r.field(list[i], p, "speed"), key_path(p, "speed")));
      AgentFrame a;
      a.id = r.integer(r.field(list[i], p, "id"), key_path(p, "id"));
      a.type = type;
      a.state.x = pose[0], a.state.y = pose[1], a.state.heading = pose[2];
      a.state.width = size[0], a.state.length = size[1];
      a.state.vx = speed * std::cos(pose[2]), a.state.vy = speed * std::sin(pose[2]);
      a.state.valid = true;
      out.push_back(a);
    }
  }
  return out;
}

void read_expected(const Reader& r, const json& root, Fixture* f) {
  const json& e = r.field(root, "", "expected");
  f->expected_is_list = e.is_array();
  f->expected = e.is_array() ? e : json::array({e});
  for (size_t i = 0; i < f->expected.size(); ++i) {
    const std::string p = f->expected_is_list ? cat("expected[", i, "]") : std::string("expected");
    const json& stats = r.array(r.field(f->expected[i], p, "statistics"), key_path(p, "statistics"));
    for (size_t k = 0; k < stats.size(); ++k) {
      const std::string sp = cat(p, ".statistics[", k, "]");
      const json& s = r.array(stats[k], sp, 2);
      TDDM_CHECK(s[0].is_string(), r.file, ": key '", sp, "[0]' must be a statistic type (string)");
      if (!s[1].is_boolean()) r.number(s[1], cat(sp, "[1]"));
    }
  }
}

}  // namespace

Fixture read_fixture(const std::string& path, const std::string& metric) {
  TDDM_CHECK(file_exists(path), path, ": no such fixture file");
  json root;
  try {
    root = json::parse(quote_python_constants(read_text(path)));
  } catch (const json::exception& e) {
    fail(path, ": not valid JSON (", e.what(), ")");
  }
  const Reader r{path};
  Fixture f;
  f.path = path;
  f.metric = metric.empty() ? std::filesystem::path(path).parent_path().filename().string() : metric;
  int64_t t = 0;
  f.ego.push_back(read_ego(r, r.field(root, "", "ego"), "ego", &t));
  f.time_us.push_back(t);
  f.agents.push_back(read_world(r, r.field(root, "", "world"), "world"));
  const json none = json::array();
  const json& ego_future = root.contains("ego_future_states") ? r.array(root["ego_future_states"], "ego_future_states") : none;
  const json& world_future = root.contains("world_future_states") ? r.array(root["world_future_states"], "world_future_states") : none;
  TDDM_CHECK(ego_future.size() == world_future.size(), path, ": key 'world_future_states' holds ", world_future.size(),
             " states but 'ego_future_states' ", ego_future.size(), " (they must pair up)");
  for (size_t i = 0; i < ego_future.size(); ++i) {
    f.ego.push_back(read_ego(r, ego_future[i], cat("ego_future_states[", i, "]"), &t));
    f.time_us.push_back(t);
    f.agents.push_back(read_world(r, world_future[i], cat("world_future_states[", i, "]")));
  }
  // The devkit's mock scenario steps by the first future state's interval (0.5 s without one).
  if (f.time_us.size() > 1) f.database_interval = double(f.time_us[1] - f.time_us[0]) * 1e-6;
  if (root.contains("expert_ego_states")) {
    const json& expert = r.array(root["expert_ego_states"], "expert_ego_states");
    for (size_t i = 0; i < expert.size(); ++i) {
      f.expert.push_back(read_ego(r, expert[i], cat("expert_ego_states[", i, "]"), &t));
      f.expert_time_us.push_back(t);
    }
  }
  if (root.contains("metric_parameters")) {
    f.metric_parameters = root["metric_parameters"];
    TDDM_CHECK(f.metric_parameters.is_object(), path, ": key 'metric_parameters' must be an object");
  }
  read_expected(r, root, &f);
  return f;
}

// ---- the devkit test's comparison ----

namespace {

double expected_value(const json& v) {
  if (v.is_boolean()) return v.get<bool>() ? 1.0 : 0.0;
  if (v.is_string()) return v == "NaN" ? NAN : (v == "-Infinity" ? -INFINITY : INFINITY);
  return v.get<double>();
}

// np.isclose(a, b, rtol=1e-5, atol=1e-2): equal infinities match, NaN never does.
bool isclose(double expected, double value) {
  if (std::isinf(expected) || std::isinf(value)) return expected == value;
  return std::abs(expected - value) <= 1e-2 + 1e-5 * std::abs(value);
}

double round2(double v) { return std::isfinite(v) ? std::nearbyint(v * 100.0) / 100.0 : v; }

void compare_series(const json& expected, const TimeSeries& ts, const std::string& where, std::vector<std::string>* out) {
  const json& stamps = expected.value("time_stamps", json::array());
  const json& values = expected.value("values", json::array());
  bool stamps_equal = stamps.size() == ts.time_us.size();
  for (size_t i = 0; stamps_equal && i < stamps.size(); ++i) stamps_equal = stamps[i].is_number() && stamps[i].get<double>() == double(ts.time_us[i]);
  if (!stamps_equal) out->push_back(cat(where, "time series: time stamps differ"));
  if (values.size() != ts.values.size()) {
    out->push_back(cat(where, "time series: ", ts.values.size(), " values, expected ", values.size()));
    return;
  }
  for (size_t i = 0; i < values.size(); ++i)
    if (round2(ts.values[i]) != expected_value(values[i]))
      out->push_back(cat(where, "time series value ", i, ": ", round2(ts.values[i]), " (rounded), expected ", values[i].dump()));
}

}  // namespace

std::vector<std::string> compare(const Fixture& f, const std::vector<MetricResult>& results) {
  std::vector<std::string> out;
  if (results.size() != f.expected.size())
    return {cat(results.size(), " metric results, the fixture expects ", f.expected.size())};
  for (size_t i = 0; i < results.size(); ++i) {
    const std::string where = f.expected.size() > 1 ? cat("result ", i, ": ") : "";
    const json& stats = f.expected[i]["statistics"];
    const auto& got = results[i].statistics;
    if (stats.size() != got.size()) {
      out.push_back(cat(where, got.size(), " statistics, expected ", stats.size()));
      continue;
    }
    for (size_t k = 0; k < got.size(); ++k) {
      const std::string type = stats[k][0].get<std::string>();
      if (type != got[k].type) out.push_back(cat(where, "statistic ", k, ": type ", got[k].type, ", expected ", type));
      else if (!isclose(expected_value(stats[k][1]), got[k].value))
        out.push_back(cat(where, "statistic ", k, " (", type, "): ", got[k].value, ", expected ", stats[k][1].dump()));
    }
    // As the devkit: only a non-empty expected series is checked, and only if the metric yields one.
    const json series = f.expected[i].value("time_series", json::object());
    if (series.is_object() && !series.empty() && results[i].time_series) compare_series(series, *results[i].time_series, where, &out);
  }
  return out;
}

// ---- output in the fixture's layout ----

namespace {

std::string number_text(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  return json(v).dump();
}

std::string statistic_text(const Statistic& s) {
  std::string value = number_text(s.value);
  if (s.type == "BOOLEAN") value = s.value != 0 ? "true" : "false";
  if (s.type == "COUNT" && std::isfinite(s.value)) value = std::to_string(int64_t(std::llround(s.value)));
  return cat("[", json(s.type).dump(), ", ", value, "]");
}

std::string result_text(const MetricResult& r, bool with_series) {
  std::string out = "{\"statistics\": [";
  for (size_t k = 0; k < r.statistics.size(); ++k) out += (k ? ", " : "") + statistic_text(r.statistics[k]);
  out += "]";
  if (with_series) {
    out += ", \"time_series\": {";
    if (r.time_series) {
      out += "\"time_stamps\": [";
      for (size_t i = 0; i < r.time_series->time_us.size(); ++i) out += cat(i ? ", " : "", r.time_series->time_us[i]);
      out += "], \"values\": [";
      for (size_t i = 0; i < r.time_series->values.size(); ++i) out += (i ? ", " : "") + number_text(round2(r.time_series->values[i]));
      out += "]";
    }
    out += "}";
  }
  return out + "}";
}

}  // namespace

std::string results_to_json(const Fixture& f, const std::vector<MetricResult>& results) {
  std::string out = f.expected_is_list ? "[" : "";
  for (size_t i = 0; i < results.size(); ++i) {
    const bool with_series = i < f.expected.size() && f.expected[i].contains("time_series");
    out += (i ? ", " : "") + result_text(results[i], with_series);
  }
  return out + (f.expected_is_list ? "]" : "");
}

}  // namespace tddm::sim::nuplan
