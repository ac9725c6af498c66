#include "world/generate.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <nlohmann/json.hpp>

#include "data/features.h"
#include "data/scenario_io.h"
#include "data/scenario_types.h"
#include "data/scene_dataset.h"
#include "sim/metrics.h"
#include "util/error.h"
#include "util/files.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/rng.h"
#include "util/threads.h"
#include "world/tags.h"
#include "world/templates.h"

namespace tddm::world {

uint64_t scenario_seed(uint64_t seed, int64_t index) { return Rng::derive(seed, uint64_t(index)).next_u64(); }

std::string scenario_id(uint64_t seed, int64_t index) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%llu-%06lld", static_cast<unsigned long long>(seed), static_cast<long long>(index));
  return buf;
}

std::string expert_log_problem(const data::Scenario& s, double* score) {
  const sim::MetricParams p;
  const sim::ScenarioMetrics m = sim::score_log(s, p);
  if (score) *score = m.score;
  for (int i = 0; i < 4; ++i)
    if (m.value[i] < 1.0) return cat(sim::kMetricNames[i], " = ", m.value[i]);
  if (!m.collisions.empty()) return cat("contact with track ", m.collisions.front().track_id, " at step ", m.collisions.front().step);
  if (m.value[7] < 1.0) return cat("not comfortable: ", m.comfort_violation);
  // The whole log is a training target (history and future frames too), not only the window.
  const std::string comfort = sim::comfort_violation(s.ego, s.dt, p);
  if (!comfort.empty()) return cat("not comfortable over the whole log: ", comfort);
  for (int64_t f = 0; f < s.num_frames; ++f) {
    const data::Box eb = data::ego_box(s.ego[f], s.ego_geometry);
    for (const data::Vec2 c : eb.corners())
      if (s.map.distance_outside_drivable(c) > p.max_outside_drivable) return cat("off the drivable area at frame ", f);
    for (const data::Track& t : s.tracks) {
      const data::AgentState& a = t.states[f];
      if (!a.valid || std::hypot(a.x - eb.center.x, a.y - eb.center.y) > 0.5 * (a.length + eb.length) + 2.0) continue;
      if (data::boxes_overlap(eb, a.box())) return cat("contact with track ", t.id, " at frame ", f);
    }
  }
  return "";
}

namespace {
bool reachable(const data::Map& map, int from, int to) {
  for (int64_t a : map.lanes[from].successors) {
    const int ia = map.lane_index(a);
    if (ia == to) return true;
    for (int64_t b : map.lanes[ia].successors)
      if (map.lane_index(b) == to) return true;
  }
  return false;
}
}  // namespace

ScenarioStats stats_of(const data::Scenario& s) {
  ScenarioStats st;
  st.type = data::scenario_type_index(s.type);
  const int64_t f0 = s.sim_start_frame, f1 = std::min(s.num_frames, s.sim_start_frame + s.sim_num_steps);
  st.mean_speed = mean_ego_speed(s, f0, f1);
  for (const data::Track& t : s.tracks) {
    if (!data::is_dynamic(t.type)) continue;
    for (int64_t f = f0; f < f1; ++f)
      if (t.states[f].valid) {
        ++st.agents;
        break;
      }
  }
  st.lanes = int(s.map.lanes.size());
  // A lane change: the lane under the ego's centre switches to one it could not reach by driving on,
  // and stays there for a second (a centre running along a lane line does not count twice).
  std::vector<int> lane(size_t(s.num_frames), -1);
  for (int64_t f = 0; f < s.num_frames; ++f) {
    const data::Box b = data::ego_box(s.ego[f], s.ego_geometry);
    lane[f] = s.map.match_lane({b.center.x, b.center.y, s.ego[f].heading}, 2.0);
  }
  int settled = -1;
  for (int64_t f = 0; f + 10 <= s.num_frames; ++f) {
    const int l = lane[f];
    if (l < 0 || l == settled) continue;
    bool stays = true;
    for (int64_t g = f; g < f + 10; ++g) stays = stays && lane[g] == l;
    if (!stays) continue;
    // Driving on reaches a successor (or the one after a short lane); anything else is a change.
    if (settled >= 0 && !reachable(s.map, settled, l)) ++st.lane_changes;
    settled = l;
  }
  return st;
}

GeneratedScenario generate_scenario(uint64_t seed, int type, const std::string& id, int max_attempts) {
  TDDM_CHECK(type >= 0 && type < int(data::kScenarioTypes.size()), "unknown scenario type index ", type);
  GeneratedScenario out;
  out.stats.type = type;
  const std::string type_name(data::kScenarioTypes[type]);
  for (int attempt = 0; attempt < max_attempts; ++attempt) {
    const uint64_t attempt_seed = Rng::derive(seed, uint64_t(attempt) + 1).next_u64();
    ++out.stats.attempts;
    try {
      char map_name[40];
      std::snprintf(map_name, sizeof map_name, "world-%016llx", static_cast<unsigned long long>(attempt_seed));
      ScenarioMaker m(attempt_seed, type_name, map_name);
      const TagCheck check = build_scenario_of_type(type, m);
      data::Scenario s = m.run(id);
      std::string why = check(s, m.expert(), m.map());
      if (!why.empty()) {
        ++out.stats.rejected_type;
        out.stats.reasons.push_back("type: " + why);
        continue;
      }
      double score = 0;
      why = expert_log_problem(s, &score);
      if (!why.empty()) {
        ++out.stats.rejected_expert;
        out.stats.reasons.push_back("expert: " + why);
        continue;
      }
      const ScenarioStats log_stats = stats_of(s);
      out.stats.mean_speed = log_stats.mean_speed;
      out.stats.agents = log_stats.agents;
      out.stats.lanes = log_stats.lanes;
      out.stats.lane_changes = m.expert().lane_changes;
      out.stats.agent_overlaps = m.sim().agent_collisions;
      out.stats.log_score = score;
      out.scenario = std::move(s);
      out.ok = true;
      return out;
    } catch (const Error& e) {
      ++out.stats.rejected_type;
      out.stats.reasons.push_back(std::string("layout: ") + e.what());
    }
  }
  return out;
}

std::vector<int> parse_types(const std::vector<std::string>& names) {
  std::vector<int> out;
  for (const std::string& n : names) {
    if (n == "all") {
      for (size_t i = 0; i < data::kScenarioTypes.size(); ++i) out.push_back(int(i));
      continue;
    }
    const int idx = data::scenario_type_index(n);
    if (idx < 0) {
      std::string known;
      for (auto t : data::kScenarioTypes) known += (known.empty() ? "" : ", ") + std::string(t);
      fail("--types: unknown scenario type '", n, "' (known: ", known, ")");
    }
    out.push_back(idx);
  }
  return out;
}

namespace {

nlohmann::json stats_json(const std::vector<ScenarioStats>& stats, const GenerateReport& r) {
  nlohmann::json j;
  j["scenarios"] = stats.size();
  j["failed"] = r.failed;
  j["scenes"] = r.scenes;
  j["seconds"] = r.seconds;
  int attempts = 0, rt = 0, re = 0;
  std::map<std::string, int> reasons;
  for (const auto& s : stats) {
    attempts += s.attempts, rt += s.rejected_type, re += s.rejected_expert;
    for (const auto& why : s.reasons) reasons[why.substr(0, why.find(' ', why.find(':') + 2))]++;
  }
  j["attempts"] = attempts;
  j["rejected_type"] = rt;
  j["rejected_expert"] = re;
  j["expert_rejection_rate"] = attempts - rt > 0 ? double(re) / double(attempts - rt) : 0.0;
  j["reasons"] = reasons;
  return j;
}

}  // namespace

std::string summary_table(const std::vector<ScenarioStats>& stats, bool with_rejections) {
  struct Acc {
    int n = 0, attempts = 0, rt = 0, re = 0, lc = 0, overlaps = 0;
    double speed = 0, agents = 0, lanes = 0, score = 0;
  };
  std::map<int, Acc> by;
  Acc all;
  for (const ScenarioStats& s : stats) {
    for (Acc* a : {&by[s.type], &all}) {
      a->n++, a->attempts += s.attempts, a->rt += s.rejected_type, a->re += s.rejected_expert;
      a->lc += s.lane_changes, a->overlaps += s.agent_overlaps;
      a->speed += s.mean_speed, a->agents += s.agents, a->lanes += s.lanes, a->score += s.log_score;
    }
  }
  std::string out;
  char line[320];
  std::snprintf(line, sizeof line, "%-56s %6s %9s %7s %6s %8s", "type", "count", "speed m/s", "agents", "lanes", "lane chg");
  out += line;
  if (with_rejections) out += "  attempts  rej.type  rej.expert  log score";
  out += "\n";
  auto row = [&](const std::string& name, const Acc& a) {
    const double n = std::max(1, a.n);
    std::snprintf(line, sizeof line, "%-56s %6d %9.2f %7.1f %6.1f %8.2f", name.c_str(), a.n, a.speed / n, a.agents / n,
                  a.lanes / n, a.lc / n);
    out += line;
    if (with_rejections) {
      const double valid = std::max(1, a.attempts - a.rt);
      std::snprintf(line, sizeof line, "  %8d  %7.1f%%  %9.1f%%  %9.3f", a.attempts, 100.0 * a.rt / std::max(1, a.attempts),
                    100.0 * a.re / valid, a.score / n);
      out += line;
    }
    out += "\n";
  };
  for (auto& [t, a] : by) row(t >= 0 ? std::string(data::kScenarioTypes[t]) : "(unknown)", a);
  row("all", all);
  if (with_rejections)
    out += "rej.type: attempts whose log did not show the type; rej.expert: of the rest, attempts whose expert log "
           "failed the simulator's checks (contact, drivable area, direction, progress, comfort).\n";
  return out;
}

namespace {

// One block of generated scenarios with their scene samples, in file order.
struct Block {
  std::vector<GeneratedScenario> results;
  std::vector<std::vector<data::SceneSample>> samples;
};

// Writes blocks on its own thread while the workers generate the next ones (compression is much of
// the work); blocks are written in the order they were queued, so the files do not depend on timing.
class BlockWriter {
 public:
  BlockWriter(const std::string& dir, bool scenes, int threads, GenerateReport& report)
      : scenarios_(dir + "/scenarios.h5"), report_(report) {
    scenarios_.set_world_version(kWorldVersion);
    if (scenes) {
      data::SceneWriteOptions so;
      so.threads = threads;
      scenes_ = std::make_unique<data::SceneDatasetWriter>(dir + "/scenes.h5", so);
    }
    thread_ = std::thread([this] { run(); });
  }
  ~BlockWriter() {
    if (thread_.joinable()) finish_thread();
  }
  // Queues a block, waiting while two are already waiting (bounded memory).
  void push(Block b) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return queue_.size() < 2 || error_; });
    if (error_) std::rethrow_exception(error_);
    queue_.push_back(std::move(b));
    cv_.notify_all();
  }
  // Writes what is left, closes both files (temp + rename) and rethrows a writing error.
  void close() {
    finish_thread();
    if (error_) std::rethrow_exception(error_);
    scenarios_.close();
    if (scenes_) scenes_->close();
  }
  double busy_seconds() const { return busy_; }

 private:
  void finish_thread() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void run() {
    for (;;) {
      Block b;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return !queue_.empty() || done_; });
        if (queue_.empty()) return;
        b = std::move(queue_.front());
        queue_.pop_front();
        cv_.notify_all();
      }
      try {
        Timer t;
        write(b);
        busy_ += t.seconds();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu_);
        error_ = std::current_exception();
        cv_.notify_all();
        return;
      }
    }
  }
  void write(Block& b) {
    for (size_t i = 0; i < b.results.size(); ++i) {
      if (!b.results[i].ok) {
        ++report_.failed;
        continue;
      }
      scenarios_.add(b.results[i].scenario);
      for (const data::SceneSample& s : b.samples[i]) scenes_->add(s);
      report_.scenes += int64_t(b.samples[i].size());
      report_.stats.push_back(std::move(b.results[i].stats));
    }
  }

  data::ScenarioWriter scenarios_;
  std::unique_ptr<data::SceneDatasetWriter> scenes_;
  GenerateReport& report_;
  std::deque<Block> queue_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::exception_ptr error_;
  double busy_ = 0;
  std::thread thread_;
};

}  // namespace

GenerateReport generate_dataset(const GenerateOptions& opt) {
  TDDM_CHECK(!opt.out_dir.empty(), "generate: --out is required");
  TDDM_CHECK(opt.count > 0 && opt.count <= kMaxGeneratedScenarios, "generate: --scenarios must lie in [1, ",
             kMaxGeneratedScenarios, "], got ", opt.count);
  TDDM_CHECK(opt.jobs >= 0, "generate: --jobs must be >= 0, got ", opt.jobs);
  std::vector<int> types = opt.types;
  if (types.empty())
    for (size_t i = 0; i < data::kScenarioTypes.size(); ++i) types.push_back(int(i));
  make_dirs(opt.out_dir);
  if (opt.jobs > 0) set_num_threads(opt.jobs);
  const int jobs = num_threads();
  Timer timer;
  GenerateReport report;
  BlockWriter writer(opt.out_dir, opt.scenes, jobs, report);
  Progress bar(opt.count, "generate", opt.progress);
  const int64_t block = std::max<int64_t>(8, 8 * jobs);
  for (int64_t b0 = 0; b0 < opt.count; b0 += block) {
    const int64_t n = std::min(block, opt.count - b0);
    Block b;
    b.results.resize(n);
    b.samples.resize(n);
    parallel_for_ordered(n, 0, [&](int64_t i) {
      const int64_t idx = b0 + i;
      try {
        b.results[i] = generate_scenario(scenario_seed(opt.seed, idx), types[idx % int64_t(types.size())], scenario_id(opt.seed, idx));
        if (b.results[i].ok && opt.scenes)
          for (int64_t f : data::sample_frames(b.results[i].scenario, opt.scene_every))
            b.samples[i].push_back(data::scene_from_log(b.results[i].scenario, f));
      } catch (const std::exception& e) {
        fail("scenario ", scenario_id(opt.seed, idx), ": ", e.what());
      }
      bar.advance();
    });
    writer.push(std::move(b));
  }
  writer.close();
  bar.finish();
  report.seconds = timer.seconds();
  nlohmann::json j = stats_json(report.stats, report);
  j["seed"] = opt.seed;
  j["jobs"] = jobs;
  j["writer_busy_seconds"] = writer.busy_seconds();
  j["table"] = summary_table(report.stats, true);
  write_text_atomic(opt.out_dir + "/summary.json", j.dump(2) + "\n");
  return report;
}

}  // namespace tddm::world
