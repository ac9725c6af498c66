#include "data/stats.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "data/scene_dataset.h"
#include "util/error.h"
#include "util/files.h"
#include "util/parallel.h"

namespace tddm::data {

const std::vector<NormKey>& norm_keys() {
  static const std::vector<NormKey> keys = {
      {"ego_current_state", kEgoCols, {0, 1, 4, 5, 6, 7, 8, 9}},
      {"ego_agent_past", kEgoPastCols, {0, 1, 4, 5}},
      {"neighbor_agents_past", kAgentCols, {0, 1, 4, 5, 6, 7}},
      {"static_objects", kStaticCols, {0, 1, 4, 5}},
      {"lanes", kLaneCols, {0, 1, 2, 3, 4, 5, 6, 7}},
      {"lanes_speed_limit", 1, {0}},
      {"route_lanes", kLaneCols, {0, 1, 2, 3, 4, 5, 6, 7}},
      {"route_lanes_speed_limit", 1, {0}},
  };
  return keys;
}

namespace {

constexpr const char* kStatsFormat = "tddm.norm_stats";
constexpr int64_t kStatsVersion = 1;

ColumnStats unit(int columns) { return {std::vector<float>(columns, 0.0f), std::vector<float>(columns, 1.0f)}; }

bool all_zero(const float* row, int n) {
  for (int i = 0; i < n; ++i)
    if (row[i] != 0.0f) return false;
  return true;
}

std::vector<float> floats_of(const json& j, size_t n, const std::string& where, bool positive) {
  TDDM_CHECK(j.is_array() && j.size() == n, where, ": must be a list of ", n, " numbers");
  std::vector<float> out;
  for (const json& v : j) {
    TDDM_CHECK(v.is_number(), where, ": must be a list of ", n, " numbers");
    const double x = v.get<double>();
    TDDM_CHECK(std::isfinite(x) && (!positive || x > 0), where, ": ", x, positive ? " is not a positive number" : " is not finite");
    out.push_back(float(x));
  }
  return out;
}

ColumnStats column_stats_from(const json& j, int columns, const std::string& where) {
  TDDM_CHECK(j.is_object(), where, ": must be an object with 'mean' and 'std'");
  for (auto it = j.begin(); it != j.end(); ++it)
    TDDM_CHECK(it.key() == "mean" || it.key() == "std", where, ": unknown key '", it.key(), "'");
  TDDM_CHECK(j.contains("mean") && j.contains("std"), where, ": needs 'mean' and 'std'");
  return {floats_of(j["mean"], size_t(columns), where + ".mean", false),
          floats_of(j["std"], size_t(columns), where + ".std", true)};
}

}  // namespace

NormStats NormStats::identity() {
  NormStats s;
  for (const NormKey& k : norm_keys()) s.keys[k.name] = unit(k.columns);
  s.trajectory = unit(4);
  s.source = "identity";
  return s;
}

NormStats NormStats::diffusion_planner() {
  NormStats s;
  auto set = [&](const char* key, std::vector<float> mean, std::vector<float> std) { s.keys[key] = {mean, std}; };
  set("ego_current_state", {10, 0, 0, 0, 0, 0, 0, 0, 0, 0}, {20, 20, 1, 1, 20, 20, 20, 20, 1, 1});
  set("ego_agent_past", {0, 0, 0, 0, 0, 0, 0}, {20, 20, 1, 1, 20, 20, 1});
  set("neighbor_agents_past", {10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}, {20, 20, 1, 1, 20, 20, 20, 20, 1, 1, 1});
  set("static_objects", {10, 0, 0, 0, 0, 0, 0, 0, 0, 0}, {20, 20, 1, 1, 20, 20, 1, 1, 1, 1});
  const std::vector<float> lane_mean = {10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<float> lane_std = {20, 20, 20, 20, 20, 20, 20, 20, 1, 1, 1, 1};
  set("lanes", lane_mean, lane_std);
  set("route_lanes", lane_mean, lane_std);
  set("lanes_speed_limit", {0}, {20});
  set("route_lanes_speed_limit", {0}, {20});
  s.trajectory = {{10, 0, 0, 0}, {20, 20, 1, 1}};
  s.source = "diffusion_planner";
  return s;
}

json NormStats::to_json() const {
  json j;
  j["format"] = kStatsFormat;
  j["version"] = kStatsVersion;
  j["source"] = source;
  j["num_samples"] = num_samples;
  for (const auto& [name, st] : keys) j["keys"][name] = {{"mean", st.mean}, {"std", st.std}};
  j["trajectory"] = {{"mean", trajectory.mean}, {"std", trajectory.std}};
  return j;
}

NormStats NormStats::from_json(const json& j, const std::string& where) {
  try {
    return from_json_checked(j, where);
  } catch (const json::exception& e) {  // a value of the wrong JSON type (a string for num_samples, ...)
    fail(where, ": ", e.what());
  }
}

NormStats NormStats::from_json_checked(const json& j, const std::string& where) {
  TDDM_CHECK(j.is_object(), where, ": not a JSON object");
  const std::set<std::string> known = {"format", "version", "source", "num_samples", "keys", "trajectory"};
  for (auto it = j.begin(); it != j.end(); ++it) TDDM_CHECK(known.count(it.key()), where, ": unknown key '", it.key(), "'");
  TDDM_CHECK(j.value("format", "") == kStatsFormat, where, ": key 'format' must be '", kStatsFormat, "'");
  TDDM_CHECK(j.contains("version") && j["version"] == kStatsVersion, where, ": key 'version' must be ", kStatsVersion);
  NormStats s;
  s.source = j.value("source", "");
  s.num_samples = j.value("num_samples", int64_t(0));
  TDDM_CHECK(j.contains("keys") && j["keys"].is_object(), where, ": key 'keys' missing");
  for (auto it = j["keys"].begin(); it != j["keys"].end(); ++it) {
    const bool known_key = std::any_of(norm_keys().begin(), norm_keys().end(), [&](const NormKey& k) { return k.name == it.key(); });
    TDDM_CHECK(known_key, where, ": key 'keys.", it.key(), "' is not a normalized key");
  }
  for (const NormKey& k : norm_keys()) {
    TDDM_CHECK(j["keys"].contains(k.name), where, ": key 'keys.", k.name, "' missing");
    s.keys[k.name] = column_stats_from(j["keys"][k.name], k.columns, cat(where, ": key 'keys.", k.name, "'"));
  }
  TDDM_CHECK(j.contains("trajectory"), where, ": key 'trajectory' missing");
  s.trajectory = column_stats_from(j["trajectory"], 4, where + ": key 'trajectory'");
  return s;
}

NormStats NormStats::load(const std::string& path) {
  json j;
  try {
    j = json::parse(read_text(path));
  } catch (const json::exception& e) {  // parse errors, and numbers beyond double (out_of_range)
    fail(path, ": not valid JSON (", e.what(), ")");
  }
  return from_json(j, path);
}

void NormStats::save(const std::string& path) const { write_text_atomic(path, to_json().dump(2) + "\n"); }

void NormStats::normalize(const std::string& key, float* data, size_t rows) const {
  auto it = keys.find(key);
  TDDM_CHECK(it != keys.end(), "normalization statistics lack key '", key, "'");
  const int n = int(it->second.mean.size());
  const float* mean = it->second.mean.data();
  const float* std = it->second.std.data();
  for (size_t r = 0; r < rows; ++r) {
    float* row = data + r * size_t(n);
    if (all_zero(row, n)) continue;
    for (int c = 0; c < n; ++c) row[c] = (row[c] - mean[c]) / std[c];
  }
}

void NormStats::normalize(SceneSample& s) const {
  for (const NormKey& k : norm_keys()) {
    std::vector<float>& v = *s.floats(k.name);
    normalize(k.name, v.data(), v.size() / size_t(k.columns));
  }
  float* f = s.neighbor_agents_future.data();
  for (size_t r = 0; r < s.neighbor_agents_future.size() / 3; ++r, f += 3) {
    if (all_zero(f, 3)) continue;
    f[0] = (f[0] - trajectory.mean[0]) / trajectory.std[0];
    f[1] = (f[1] - trajectory.mean[1]) / trajectory.std[1];
  }
}

void NormStats::normalize_trajectory(const float* xyh, size_t n, float* out) const {
  const float* m = trajectory.mean.data();
  const float* sd = trajectory.std.data();
  for (size_t i = 0; i < n; ++i, xyh += 3, out += 4) {
    out[0] = (xyh[0] - m[0]) / sd[0];
    out[1] = (xyh[1] - m[1]) / sd[1];
    out[2] = (std::cos(xyh[2]) - m[2]) / sd[2];
    out[3] = (std::sin(xyh[2]) - m[3]) / sd[3];
  }
}

void NormStats::denormalize_trajectory(const float* in, size_t n, float* xyh) const {
  const float* m = trajectory.mean.data();
  const float* sd = trajectory.std.data();
  for (size_t i = 0; i < n; ++i, in += 4, xyh += 3) {
    xyh[0] = in[0] * sd[0] + m[0];
    xyh[1] = in[1] * sd[1] + m[1];
    xyh[2] = std::atan2(in[3] * sd[3] + m[3], in[2] * sd[2] + m[2]);
  }
}

// ---- computing statistics ----

namespace {

struct Moments {
  std::vector<double> sum, sq;
  std::vector<int64_t> rows;
  void resize(size_t n) { sum.assign(n, 0), sq.assign(n, 0), rows.assign(n, 0); }
  void add(const Moments& o) {
    for (size_t i = 0; i < sum.size(); ++i) sum[i] += o.sum[i], sq[i] += o.sq[i], rows[i] += o.rows[i];
  }
};

// Per key: one slot per column; the last Moments is the trajectory's x.
using ChunkMoments = std::vector<Moments>;

ChunkMoments empty_moments() {
  ChunkMoments m(norm_keys().size() + 1);
  for (size_t k = 0; k < norm_keys().size(); ++k) m[k].resize(size_t(norm_keys()[k].columns));
  m.back().resize(1);
  return m;
}


size_t key_index(const char* name) {
  const auto& keys = scene_keys();
  for (size_t i = 0; i < keys.size(); ++i)
    if (std::string(keys[i].name) == name) return i;
  fail("unknown scene key '", name, "'");
}

ChunkMoments chunk_moments(const SceneDataset& d, int64_t c, int64_t limit) {
  ChunkMoments m = empty_moments();
  const auto chunk = d.read_chunk(c);
  const int64_t end = std::min(chunk->first + chunk->count, limit);
  for (size_t k = 0; k < norm_keys().size(); ++k) {
    const NormKey& nk = norm_keys()[k];
    const size_t ki = key_index(nk.name);
    for (int64_t i = chunk->first; i < end; ++i) {
      const float* v = chunk->floats(ki, i);
      const size_t rows = elements(scene_keys()[ki]) / size_t(nk.columns);
      for (size_t r = 0; r < rows; ++r, v += nk.columns) {
        if (all_zero(v, nk.columns)) continue;  // padding
        for (int col : nk.continuous) {
          m[k].sum[col] += v[col], m[k].sq[col] += double(v[col]) * v[col], ++m[k].rows[col];
        }
      }
    }
  }
  const size_t fi = key_index("ego_agent_future");
  for (int64_t i = chunk->first; i < end; ++i) {
    const float* v = chunk->floats(fi, i);
    for (int t = 0; t < kFuture; ++t) m.back().sum[0] += v[3 * t], m.back().sq[0] += double(v[3 * t]) * v[3 * t];
    m.back().rows[0] += kFuture;
  }
  return m;
}

// Mean and population std; a constant column (std below 1e-6) keeps std 1 so it maps to v - mean.
std::pair<float, float> mean_std(const Moments& m, size_t col) {
  if (m.rows[col] == 0) return {0.0f, 1.0f};
  const double n = double(m.rows[col]), mean = m.sum[col] / n;
  const double var = std::max(0.0, m.sq[col] / n - mean * mean);
  const double sd = std::sqrt(var);
  return {float(mean), sd < 1e-6 ? 1.0f : float(sd)};
}

}  // namespace

NormStats compute_stats(const std::vector<std::string>& files, int64_t max_samples) {
  TDDM_CHECK(!files.empty(), "compute_stats: no data files");
  ChunkMoments total = empty_moments();
  int64_t samples = 0;
  for (const std::string& path : files) {
    const SceneDataset d(path);
    const int64_t limit = max_samples > 0 ? std::min(d.size(), max_samples - samples) : d.size();
    if (limit <= 0) break;
    const int64_t chunks = (limit + d.chunk_samples() - 1) / d.chunk_samples();
    std::vector<ChunkMoments> parts(static_cast<size_t>(chunks));
    parallel_for_ordered(chunks, 0, [&](int64_t c) { parts[size_t(c)] = chunk_moments(d, c, limit); });
    for (const ChunkMoments& p : parts)
      for (size_t k = 0; k < total.size(); ++k) total[k].add(p[k]);
    samples += limit;
  }
  TDDM_CHECK(samples > 0, "compute_stats: the data files hold no samples");
  NormStats s = NormStats::identity();
  for (size_t k = 0; k < norm_keys().size(); ++k) {
    const NormKey& nk = norm_keys()[k];
    for (int col : nk.continuous) {
      auto [mean, sd] = mean_std(total[k], size_t(col));
      s.keys[nk.name].mean[col] = mean, s.keys[nk.name].std[col] = sd;
    }
  }
  auto [mx, sx] = mean_std(total.back(), 0);
  s.trajectory = {{mx, 0, 0, 0}, {sx, sx, 1, 1}};
  s.source = files.size() == 1 ? files[0] : cat(files[0], " (+", files.size() - 1, " more)");
  s.num_samples = samples;
  return s;
}

}  // namespace tddm::data
