// The world commands: tddm generate (the synthetic world -> scenarios.h5 + scenes.h5), tddm render (one
// scenario at one instant -> SVG), tddm summarize (per-type figures of a scenario file) and tddm gallery
// (one rendered scenario per type, the pictures in docs/scenarios).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "data/render.h"
#include "data/scenario_io.h"
#include "data/scenario_types.h"
#include "cli/cli.h"
#include "util/error.h"
#include "util/files.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/threads.h"
#include "world/generate.h"
#include "world/tags.h"

namespace tddm::cli {

namespace {

// "--types a,b c" -> {a, b, c}
std::vector<std::string> split_names(const std::vector<std::string>& raw) {
  std::vector<std::string> out;
  for (const std::string& r : raw) {
    std::stringstream ss(r);
    std::string item;
    while (std::getline(ss, item, ','))
      if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct GenerateArgs {
  std::string out;
  int64_t count = 0;
  uint64_t seed = 1;
  std::vector<std::string> types;
  int jobs = 0;
  int every = 5;
  bool summary = false, no_scenes = false, quiet = false;
};

void run_generate(const GenerateArgs& a) {
  world::GenerateOptions opt;
  opt.out_dir = a.out;
  opt.count = a.count;
  opt.seed = a.seed;
  opt.types = world::parse_types(split_names(a.types));
  opt.jobs = a.jobs;
  opt.scenes = !a.no_scenes;
  opt.scene_every = a.every;
  opt.progress = !a.quiet;
  TDDM_CHECK(a.every >= 1, "--every must be >= 1, got ", a.every);
  const world::GenerateReport r = world::generate_dataset(opt);
  std::printf("wrote %zu scenarios (%lld left out) and %lld scene samples to %s in %.1f s (%.1f scenarios/s, %d threads)\n",
              r.stats.size(), (long long)r.failed, (long long)r.scenes, a.out.c_str(), r.seconds,
              double(r.stats.size()) / std::max(r.seconds, 1e-9), num_threads());
  if (a.summary) std::printf("%s", world::summary_table(r.stats, true).c_str());
}

struct RenderArgs {
  std::string scenarios, id, out;
  double time = -1;  // seconds since the scenario's first frame; < 0: the first simulated frame
  double width = 120, height = 80, ahead = 15;
  bool lane_ids = false;
};

std::string describe(const data::Scenario& s, int64_t frame) {
  const world::LeadAt lead = world::lead_at(s, frame);
  std::string text = cat("t = ", frame * s.dt, " s, ego ", std::round(s.ego[frame].speed() * 10) / 10, " m/s");
  if (lead.track >= 0) text += cat(", lead ", std::round(lead.gap * 10) / 10, " m ahead");
  return text;
}

void render_one(const data::Scenario& s, int64_t frame, const RenderArgs& a, const std::string& out) {
  data::RenderOptions o;
  o.title = cat(s.type, "  (", s.id, ")");
  o.lane_ids = a.lane_ids;
  data::SvgScene scene(s, frame, data::view_around_ego(s, frame, a.width, a.height, a.ahead), o);
  scene.add_caption(describe(s, frame));
  scene.save(out);
}

void run_render(const RenderArgs& a) {
  data::ScenarioFile file(a.scenarios);
  const int64_t idx = file.index_of(a.id);
  TDDM_CHECK(idx >= 0, a.scenarios, ": no scenario with id '", a.id, "'");
  const data::Scenario s = file.read(size_t(idx));
  const int64_t frame = a.time < 0 ? s.sim_start_frame : int64_t(std::llround(a.time / s.dt));
  TDDM_CHECK(frame >= 0 && frame < s.num_frames, "--time ", a.time, " is outside the scenario's ", s.num_frames * s.dt, " s");
  render_one(s, frame, a, a.out);
  std::printf("wrote %s (%s at frame %lld)\n", a.out.c_str(), s.id.c_str(), (long long)frame);
}

struct SummarizeArgs {
  std::string scenarios;
  int jobs = 0;
};

void run_summarize(const SummarizeArgs& a) {
  set_num_threads(a.jobs);
  data::ScenarioFile file(a.scenarios);
  std::vector<world::ScenarioStats> stats(file.size());
  parallel_for_ordered(int64_t(file.size()), 0, [&](int64_t i) { stats[size_t(i)] = world::stats_of(file.read(size_t(i))); });
  std::printf("%s: %zu scenarios\n%s", a.scenarios.c_str(), file.size(), world::summary_table(stats, false).c_str());
}

struct GalleryArgs {
  std::string out;
  uint64_t seed = 1;
  std::vector<std::string> types;
  double time = 5.0;   // seconds since the log's start (3 s into the simulated window)
  double later = 0.0;  // a second picture this many seconds after the first (0: none)
};

void run_gallery(const GalleryArgs& a) {
  make_dirs(a.out);
  std::vector<int> types = world::parse_types(split_names(a.types));
  if (types.empty()) types = world::parse_types({"all"});
  RenderArgs view;
  view.width = 110, view.height = 75;
  for (int t : types) {
    const std::string name(data::kScenarioTypes[t]);
    const world::GeneratedScenario g = world::generate_scenario(world::scenario_seed(a.seed, t), t, world::scenario_id(a.seed, t));
    TDDM_CHECK(g.ok, "gallery: every attempt at '", name, "' was rejected");
    const data::Scenario& s = g.scenario;
    const int64_t frame = std::clamp<int64_t>(std::llround(a.time / s.dt), 0, s.num_frames - 1);
    render_one(s, frame, view, cat(a.out, "/", name, ".svg"));
    if (a.later > 0)
      render_one(s, std::min(s.num_frames - 1, frame + int64_t(std::llround(a.later / s.dt))), view,
                 cat(a.out, "/", name, "-later.svg"));
    std::printf("%-56s %s (%d attempt%s)\n", name.c_str(), s.id.c_str(), g.stats.attempts, g.stats.attempts == 1 ? "" : "s");
  }
}

}  // namespace

void add_world_commands(CLI::App& app) {
  static GenerateArgs gen;
  auto* g = app.add_subcommand("generate", "generate synthetic driving scenarios: scenarios.h5 and scenes.h5");
  g->add_option("--out", gen.out, "output directory")->required();
  g->add_option("--scenarios", gen.count, "number of scenarios")->required()->check(CLI::Range(int64_t(1), world::kMaxGeneratedScenarios));
  g->add_option("--seed", gen.seed, "seed (the output depends on nothing else)");
  g->add_option("--types", gen.types, "scenario types (nuPlan names, comma separated; default: all 14, spread evenly)");
  g->add_option("--jobs", gen.jobs, "threads (0: all cores)");
  g->add_option("--every", gen.every, "a scene sample every N frames of each log (5 = 0.5 s)");
  g->add_flag("--summary", gen.summary, "print per-type figures and rejection rates");
  g->add_flag("--no-scenes", gen.no_scenes, "write scenarios.h5 only");
  g->add_flag("--quiet", gen.quiet, "no progress bar");
  g->callback([] { run_generate(gen); });

  static RenderArgs ren;
  auto* r = app.add_subcommand("render", "draw one scenario at one instant as SVG");
  r->add_option("--scenarios", ren.scenarios, "scenario file")->required();
  r->add_option("--id", ren.id, "scenario id")->required();
  r->add_option("--out", ren.out, "output .svg")->required();
  r->add_option("--time", ren.time, "seconds since the scenario's first frame (default: the first simulated frame)");
  r->add_option("--width", ren.width, "view width, m");
  r->add_option("--height", ren.height, "view height, m");
  r->add_flag("--lane-ids", ren.lane_ids, "label lanes with their ids");
  r->callback([] { run_render(ren); });

  static SummarizeArgs sum;
  auto* s = app.add_subcommand("summarize", "per-type figures of a scenario file (count, ego speed, agents, lanes, lane changes)");
  s->add_option("--scenarios", sum.scenarios, "scenario file")->required();
  s->add_option("--jobs", sum.jobs, "threads (0: all cores)");
  s->callback([] { run_summarize(sum); });

  static GalleryArgs gal;
  auto* ga = app.add_subcommand("gallery", "one generated scenario of each type, rendered (docs/scenarios)");
  ga->add_option("--out", gal.out, "output directory")->required();
  ga->add_option("--seed", gal.seed, "seed");
  ga->add_option("--types", gal.types, "scenario types (default: all 14)");
  ga->add_option("--time", gal.time, "seconds since the log's start to draw");
  ga->add_option("--later", gal.later, "also draw the scene this many seconds later (0: no)");
  ga->callback([] { run_gallery(gal); });
}

}  // namespace tddm::cli
