// Inference commands: tddm plan (one sample, drawn), tddm evaluate (open loop over a scenes file).
#include <omp.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "data/batch.h"
#include "data/scene_dataset.h"
#include "infer/open_loop.h"
#include "infer/plan_svg.h"
#include "infer/plan_trace.h"
#include "infer/planner.h"
#include "infer/probe.h"
#include "cli/cli.h"
#include "util/files.h"
#include "util/h5.h"
#include "util/parallel.h"
#include "util/progress.h"

namespace tddm::cli {

namespace fs = std::filesystem;

namespace {

struct PlanOptions {
  std::string model, scenes, svg, trace;
  int64_t index = 0;
  std::vector<std::string> overrides;
};

void run_plan(const PlanOptions& o) {
  data::SceneDataset ds(o.scenes);
  TDDM_CHECK(o.index >= 0 && o.index < ds.size(), o.scenes, ": sample ", o.index, " out of range [0, ", ds.size(), ")");
  const data::SceneSample s = ds.read(o.index);
  infer::TddmPlanner planner(o.model, o.overrides);
  const infer::PlanOutput p = planner.plan_sample(s);
  const infer::OpenLoopMetrics m = infer::score_plan(p.plan, s);
  std::printf("%s sample %lld (%s, %s frame %lld): kept anchor %d (unconditional)", o.scenes.c_str(), (long long)o.index,
              s.scenario_type.c_str(), s.scenario_id.c_str(), (long long)s.frame_index, p.kept_anchor[0]);
  if (p.kept_anchor.size() > 1) std::printf(", %d (conditional)", p.kept_anchor[1]);
  std::printf("\nADE %.2f m, FDE %.2f m at 8 s; plan end (%.1f, %.1f) m, ground truth end (%.1f, %.1f) m\n", m.ade8, m.fde8,
              p.plan.back().x, p.plan.back().y, s.ego_agent_future[79 * 3], s.ego_agent_future[79 * 3 + 1]);
  if (!o.svg.empty()) {
    infer::save_plan_svg(s, p, o.svg, cat(s.scenario_type, "  ", s.scenario_id, " frame ", s.frame_index, "  ADE ", m.ade8, " m"));
    std::printf("wrote %s\n", o.svg.c_str());
  }
  if (!o.trace.empty()) {
    infer::write_plan_trace(planner, s, p, o.trace);
    std::printf("wrote %s (replay it with tools/load_in_pytorch.py)\n", o.trace.c_str());
  }
}

struct EvalOptions {
  std::string model, scenes, out;
  int jobs = 0;
  int64_t max_samples = 0;
  int64_t every = 1;
  std::string by = "type";  // rows per scenario type, or per scenario (recorded scenes are all "unlabelled")
  std::vector<std::string> overrides;
};

void run_evaluate(const EvalOptions& o) {
  infer::OpenLoopOptions opt;
  opt.jobs = o.jobs > 0 ? o.jobs : omp_get_max_threads();
  opt.max_samples = o.max_samples, opt.every = o.every, opt.by_scenario = o.by == "scenario", opt.overrides = o.overrides;
  const infer::OpenLoopRun run = infer::evaluate_open_loop(o.model, o.scenes, opt);
  const std::string md = run.table.markdown();
  std::printf("open-loop evaluation of %s on %lld samples of %s\n%s", o.model.c_str(), (long long)run.evaluated,
              o.scenes.c_str(), md.c_str());
  if (o.out.empty()) return;
  make_dirs(o.out);
  json j = run.table.to_json();
  j["model"] = o.model, j["scenes"] = o.scenes, j["samples"] = run.evaluated, j["every"] = o.every;
  write_text_atomic((fs::path(o.out) / "open_loop.json").string(), j.dump(2) + "\n");
  write_text_atomic((fs::path(o.out) / "open_loop.md").string(),
                    cat("# Open-loop evaluation\n\n`tddm evaluate --model ", o.model, " --scenes ", o.scenes, "`\n\n", md));
  write_text_atomic((fs::path(o.out) / "plans.csv").string(), run.plans_csv());
}

struct ProbeOptions {
  std::string model, scenes;
  double shift = 2.0, rotate_deg = 0.0;
  int64_t samples = 512;
  std::vector<std::string> overrides;
};

// Evenly spaced samples of the file, so every scenario type is in the probe.
void run_probe(const ProbeOptions& o) {
  data::SceneDataset ds(o.scenes);
  TDDM_CHECK(ds.size() > 0, o.scenes, ": no samples");
  TDDM_CHECK(o.samples > 0, "probe: --samples must be positive");
  const int64_t n = std::min(ds.size(), o.samples);
  std::vector<data::SceneSample> samples;
  for (int64_t i = 0; i < n; ++i) samples.push_back(ds.read(i * ds.size() / n));
  infer::TddmPlanner planner(o.model, o.overrides);
  const infer::ShiftProbe probe = infer::lateral_shift_probe(planner, samples, o.shift, o.rotate_deg * M_PI / 180.0);
  std::printf("lateral-shift probe of %s on %lld samples of %s\n%s", o.model.c_str(), (long long)n, o.scenes.c_str(),
              probe.markdown().c_str());
}

}  // namespace

void add_infer_commands(CLI::App& app) {
  static PlanOptions p;
  auto* plan = app.add_subcommand("plan", "plan one sample of a scenes file and draw it");
  plan->add_option("--model", p.model, "model folder (tddm export)")->required();
  plan->add_option("--scenes", p.scenes, "scene-tensor file")->required();
  plan->add_option("--index", p.index, "sample index")->capture_default_str();
  plan->add_option("--svg", p.svg, "picture to write");
  plan->add_option("--trace", p.trace, "HDF5 trace of every sampler call (for tools/load_in_pytorch.py)");
  plan->add_option("overrides", p.overrides, "inference.KEY=value sampler overrides");
  plan->callback([] { run_plan(p); });

  static EvalOptions e;
  static ProbeOptions pr;
  auto* probe = app.add_subcommand("probe", "lateral-shift probe: does the plan follow the scene when everything moves sideways");
  probe->add_option("--model", pr.model, "model folder (tddm export)")->required();
  probe->add_option("--scenes", pr.scenes, "scenes HDF5 file")->required();
  probe->add_option("--shift", pr.shift, "metres to the left (default 2)");
  probe->add_option("--rotate", pr.rotate_deg, "degrees counter-clockwise about the ego (default 0)");
  probe->add_option("--samples", pr.samples, "evenly spaced samples (default 512)");
  probe->add_option("overrides", pr.overrides, "inference.KEY=value sampler overrides");
  probe->callback([] { run_probe(pr); });
  auto* ev = app.add_subcommand("evaluate", "open-loop evaluation (ADE/FDE, miss, collision, off-lane) vs constant velocity");
  ev->add_option("--model", e.model, "model folder")->required();
  ev->add_option("--scenes", e.scenes, "scene-tensor file")->required();
  ev->add_option("--out", e.out, "folder for open_loop.md / open_loop.json / plans.csv (every plan beside the expert)");
  ev->add_option("--jobs", e.jobs, "threads (default: all cores)");
  ev->add_option("--max-samples", e.max_samples, "evaluate the first N samples only");
  ev->add_option("--every", e.every, "evaluate every K-th sample (spread over the file's scenarios)")->check(CLI::PositiveNumber);
  ev->add_option("--by", e.by, "rows per scenario 'type' (default) or per 'scenario'")->check(CLI::IsMember({"type", "scenario"}));
  ev->add_option("overrides", e.overrides, "inference.KEY=value sampler overrides");
  ev->callback([] { run_evaluate(e); });
}

}  // namespace tddm::cli
