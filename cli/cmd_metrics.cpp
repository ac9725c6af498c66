// tddm metrics --nuplan-fixture FILE.json: the statistics of one of nuplan-devkit's metric fixtures,
// computed by our implementation with the parameters the devkit's test uses (sim/nuplan_fixture.h),
// as a report against the fixture's expected values or, with --json, in the fixture's own layout.
#include <cstdio>
#include <string>

#include "cli/cli.h"
#include "sim/nuplan_fixture.h"
#include "util/error.h"

namespace tddm::cli {

namespace {

namespace nuplan = sim::nuplan;

struct MetricsArgs {
  std::string fixture, metric;
  bool json = false;
};

std::string expected_text(const nlohmann::json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

void print_report(const nuplan::Fixture& f, const std::vector<nuplan::MetricResult>& results) {
  const nuplan::MetricInfo& info = nuplan::metric_info(f.metric, f.path);
  std::printf("%s\n  %s (devkit %s; %s)\n", f.path.c_str(), f.metric.c_str(), info.devkit_class.c_str(), info.parameters.c_str());
  for (size_t i = 0; i < results.size(); ++i) {
    const nlohmann::json* expected = i < f.expected.size() ? &f.expected[i]["statistics"] : nullptr;
    for (size_t k = 0; k < results[i].statistics.size(); ++k) {
      const nuplan::Statistic& s = results[i].statistics[k];
      const std::string want = expected && k < expected->size() ? expected_text((*expected)[k][1]) : "-";
      std::printf("  %-8s %12.6g   expected %s\n", s.type.c_str(), s.value, want.c_str());
    }
    if (results[i].time_series) std::printf("  time series: %zu values\n", results[i].time_series->values.size());
  }
  if (!info.note.empty()) std::printf("  note: %s\n", info.note.c_str());
  const auto mismatches = nuplan::compare(f, results);
  for (const auto& m : mismatches) std::printf("  differs: %s\n", m.c_str());
  std::printf("%s\n", mismatches.empty() ? "matches the fixture (statistics within atol 1e-2, time series at 2 decimals)"
                                         : "does NOT match the fixture");
}

void run_metrics(const MetricsArgs& a) {
  const nuplan::Fixture f = nuplan::read_fixture(a.fixture, a.metric);
  const auto results = nuplan::compute(f);
  if (a.json) std::printf("%s\n", nuplan::results_to_json(f, results).c_str());
  else print_report(f, results);
}

}  // namespace

void add_metrics_commands(CLI::App& app) {
  static MetricsArgs args;
  auto* cmd = app.add_subcommand("metrics", "nuplan-devkit conformance: a devkit metric fixture's statistics, computed here");
  cmd->add_option("--nuplan-fixture", args.fixture,
                  "a devkit fixture json/<metric>/<case>.json (tests/data/nuplan_fixtures/)")->required();
  cmd->add_option("--metric", args.metric, "the devkit metric (default: the fixture's folder name)");
  cmd->add_flag("--json", args.json,
                "print the results in the fixture's 'expected' layout (time series rounded to 2 decimals)");
  cmd->callback([] { run_metrics(args); });
}

}  // namespace tddm::cli
