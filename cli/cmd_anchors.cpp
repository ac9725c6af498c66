// tddm anchors: k-means anchors of the normalized ego futures of a scene-tensor dataset.
#include <cstdio>
#include <filesystem>

#include "data/anchors.h"
#include "cli/cli.h"
#include "util/threads.h"

namespace tddm::cli {

namespace {

struct AnchorOptions {
  std::vector<std::string> data;
  std::string stats, out, svg;
  int k = 20;
  uint64_t seed = 0;
  int max_iter = 300;
  int n_init = 4;
};

void run_anchors(const AnchorOptions& o) {
  const data::NormStats stats = o.stats.empty() ? data::NormStats::diffusion_planner() : data::NormStats::load(o.stats);
  data::KMeansOptions km;
  km.k = o.k;
  km.seed = o.seed;
  km.max_iter = o.max_iter;
  km.n_init = o.n_init;
  Timer timer;
  const data::Anchors a = data::build_anchors(o.data, stats, km);
  a.save(o.out);
  const std::string svg = o.svg.empty() ? std::filesystem::path(o.out).replace_extension(".svg").string() : o.svg;
  data::draw_anchors(a, svg);
  std::printf("%d anchors from %lld samples in %d iterations (%.2f s): inertia %.4f (normalized units)\n", a.k,
              (long long)a.num_samples, a.iterations, timer.seconds(), a.inertia);
  std::printf("cluster sizes:");
  for (auto s : a.sizes) std::printf(" %lld", (long long)s);
  std::printf("\nwrote %s and %s\n", o.out.c_str(), svg.c_str());
}

}  // namespace

void add_anchor_commands(CLI::App& app) {
  static AnchorOptions o;
  auto* cmd = app.add_subcommand("anchors", "k-means trajectory anchors of a scene dataset's ego futures");
  cmd->add_option("--data", o.data, "scene-tensor file(s)")->required()->expected(1, -1);
  cmd->add_option("--stats", o.stats, "stats.json (default: Diffusion Planner's constants)");
  cmd->add_option("--k", o.k, "number of anchors")->capture_default_str();
  cmd->add_option("--seed", o.seed, "k-means++ seed")->capture_default_str();
  cmd->add_option("--max-iter", o.max_iter, "Lloyd iterations at most")->capture_default_str();
  cmd->add_option("--n-init", o.n_init, "k-means++ restarts; the lowest inertia wins")->capture_default_str();
  cmd->add_option("--out", o.out, "anchors.h5 to write")->required();
  cmd->add_option("--svg", o.svg, "picture (default: next to --out)");
  cmd->callback([] { run_anchors(o); });
}

}  // namespace tddm::cli
