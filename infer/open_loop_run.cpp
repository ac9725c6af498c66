// evaluate_open_loop: a model folder's plans over a scenes file, chunk by chunk, one planner per job.
#include <algorithm>
#include <array>
#include <cstdio>
#include <memory>

#include "data/scene_dataset.h"
#include "infer/open_loop.h"
#include "infer/planner.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/progress.h"

namespace tddm::infer {

namespace {

// The plan of sample i of `scenes`; an error names the file and the sample.
PlanOutput plan_or_fail(TddmPlanner& planner, const data::SceneSample& s, const std::string& scenes, int64_t i) {
  try {
    return planner.plan_sample(s);
  } catch (const Error& e) {
    fail(scenes, ": sample ", i, " (scenario '", s.scenario_id, "'): ", e.what());
  }
}

// Per sample: TDDM, constant velocity, the anchor nearest to constant velocity, and the anchor
// nearest to the expert (what the anchors alone can reach: their coverage of each type).
constexpr int kRows = 4;
constexpr const char* kRowNames[kRows] = {"tddm", "constant-velocity", "cv-nearest-anchor", "expert-nearest-anchor"};

struct Scored {
  std::array<OpenLoopMetrics, kRows> rows;
  std::string type;
  bool done = false;
};

}  // namespace

OpenLoopRun evaluate_open_loop(const std::string& model, const std::string& scenes, const OpenLoopOptions& opt) {
  TDDM_CHECK(opt.every >= 1, "open loop: every must be >= 1, got ", opt.every);
  data::SceneDataset ds(scenes);
  int64_t n = ds.size();
  if (opt.max_samples > 0) n = std::min(n, opt.max_samples);
  TDDM_CHECK(n > 0, scenes, ": no samples");
  std::vector<Scored> per(static_cast<size_t>(n));
  OpenLoopRun run;
  run.samples.resize(static_cast<size_t>(n));
  Progress bar((n + opt.every - 1) / opt.every, "evaluate");
  // A chunk is decoded once for all its samples.
  parallel_for_ordered(
      ds.num_chunks(), std::max(1, opt.jobs), [&] { return std::make_unique<TddmPlanner>(model, opt.overrides); },
      [&](int64_t c, TddmPlanner& planner) {
        const auto chunk = ds.read_chunk(c);
        for (int64_t i = chunk->first; i < std::min(n, chunk->first + chunk->count); ++i) {
          if (i % opt.every != 0) continue;
          const data::SceneSample s = ds.sample_from(*chunk, i);
          const PlanOutput out = plan_or_fail(planner, s, scenes, i);
          const auto expert = expert_future(s);
          const auto cv = constant_velocity_plan(s);
          const data::Anchors& anchors = planner.folder().anchors;
          Scored& r = per[size_t(i)];
          r.rows[0] = score_plan(out.plan, s);
          const int label = nearest_anchor_index(anchors, expert);
          r.rows[0].anchor_count = 1;
          r.rows[0].anchor_first = out.kept_anchor.front() == label;
          r.rows[0].anchor_last = out.kept_anchor.back() == label;
          r.rows[1] = score_plan(cv, s);
          r.rows[2] = score_plan(nearest_anchor(anchors, cv), s);
          r.rows[3] = score_plan(nearest_anchor(anchors, expert), s);
          r.type = s.scenario_type, r.done = true;
          run.samples[size_t(i)] = {i, s.scenario_id, s.frame_index, out.plan, expert};
          bar.advance();
        }
      });
  bar.finish();
  // Summed in sample order, so the table is the same for any job count.
  for (int64_t i = 0; i < n; i += opt.every) {
    const Scored& r = per[size_t(i)];
    TDDM_CHECK(r.done, scenes, ": sample ", i, " was not evaluated");
    for (int k = 0; k < kRows; ++k) {
      run.table.rows[kRowNames[k]]["all"].add(r.rows[k]);
      run.table.rows[kRowNames[k]][opt.by_scenario ? run.samples[size_t(i)].scenario_id : r.type].add(r.rows[k]);
    }
    ++run.evaluated;
  }
  // Keep only the evaluated samples.
  std::vector<OpenLoopRun::Sample> kept;
  for (int64_t i = 0; i < n; i += opt.every) kept.push_back(std::move(run.samples[size_t(i)]));
  run.samples = std::move(kept);
  return run;
}

std::string OpenLoopRun::plans_csv() const {
  std::string o = "sample,scenario_id,frame,t,plan_x,plan_y,plan_heading,expert_x,expert_y,expert_heading\n";
  char buf[256];
  for (const Sample& s : samples)
    for (int t = 0; t < data::kFuture; ++t) {
      const data::Pose &p = s.plan[size_t(t)], &e = s.expert[size_t(t)];
      std::snprintf(buf, sizeof buf, "%lld,%s,%lld,%.1f,%.3f,%.3f,%.4f,%.3f,%.3f,%.4f\n", (long long)s.index, s.scenario_id.c_str(),
                    (long long)s.frame, 0.1 * (t + 1), p.x, p.y, p.heading, e.x, e.y, e.heading);
      o += buf;
    }
  return o;
}

}  // namespace tddm::infer
