// The benchmark drivers: what they count and report (FLOPs, calls, rows, samples), never how fast.
#include <gtest/gtest.h>

#include <algorithm>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "bench/data.h"
#include "bench/model.h"
#include "bench/ops.h"
#include "bench/peak.h"
#include "bench/plan.h"
#include "bench/planners.h"
#include "bench/reference.h"
#include "data/grid_scenario.h"
#include "data/scenario_io.h"
#include "sim/baselines.h"
#include "sim/simulator.h"
#include "tests/error_of.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::bench;

using tddm::test::error_of;

namespace {

const std::string kTiny = std::string(TDDM_SOURCE_DIR) + "/configs/model/tiny.json";
const TimingOptions kQuick{1, 0.0};  // one timed batch of one call: the tests count, they do not time

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / cat("tddm_test_bench_", ::getpid(), "_", name)).string();
}

}  // namespace

TEST(BenchTiming, PercentileInterpolatesBetweenOrderStatistics) {
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 50), 2.5);
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 0), 1);
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 100), 4);
  EXPECT_DOUBLE_EQ(percentile({10, 20}, 99), 19.9);
  EXPECT_DOUBLE_EQ(percentile({}, 50), 0);
}

TEST(BenchTiming, MedianSecondsWarmsUpSizesAndTimesEachBatch) {
  int calls = 0;
  const double s = median_seconds([&] { ++calls; }, {3, 0.0});
  EXPECT_EQ(calls, 1 + 1 + 3);  // warm-up, one sizing batch of one call, three timed batches
  EXPECT_GE(s, 0.0);
}

TEST(BenchOps, OneRowPerShapePassAndThreadCountWithItsFlops) {
  OpsBenchPlan plan;
  plan.linear = {{8, 4, 6}};
  plan.attention = {{2, 5, 2, 4}};
  plan.threads = {1, 2};
  plan.timing = kQuick;
  EXPECT_DOUBLE_EQ(linear_flops(plan.linear[0]), 2.0 * 8 * 4 * 6);
  EXPECT_DOUBLE_EQ(attention_flops(plan.attention[0]), 4.0 * 2 * 5 * 5 * 2 * 2);  // B H T T dh
  const std::vector<OpRow> rows = run_ops_bench(plan);
  ASSERT_EQ(rows.size(), 8u);
  const char* order[] = {"linear", "linear", "attention", "attention"};
  for (size_t i = 0; i < rows.size(); ++i) {
    const OpRow& r = rows[i];
    EXPECT_EQ(r.op, order[i % 4]);
    EXPECT_EQ(r.pass, i % 2 == 0 ? "fwd" : "bwd");
    EXPECT_EQ(r.threads, i < 4 ? 1 : 2);
    const double forward = r.op == "linear" ? linear_flops(plan.linear[0]) : attention_flops(plan.attention[0]);
    EXPECT_DOUBLE_EQ(r.flops, r.pass == "fwd" ? forward : 2 * forward);
    EXPECT_GT(r.ms, 0);
    EXPECT_NEAR(r.gflops * r.ms * 1e6, r.flops, 1e-6 * r.flops);  // GFLOP/s is the pass's FLOPs over its time
    EXPECT_GT(r.gemm_gflops, 0);
  }
  EXPECT_EQ(rows[0].shape, "8x4x6");
  plan.attention = {{2, 5, 3, 4}};
  EXPECT_NE(error_of([&] { run_ops_bench(plan); }).find("3 heads"), std::string::npos);
}

TEST(BenchModel, RowsPerThreadCountAndAProfileOfTheStep) {
  ModelBenchOptions o;
  o.config = kTiny;
  o.batch = 4;
  o.shards = 2;
  o.threads = {1};
  o.profile = true;
  o.step_timing = o.latency_timing = kQuick;
  const ModelBench m = run_model_bench(o);
  EXPECT_GT(m.parameters, 0);
  EXPECT_EQ(m.anchors, 10);
  ASSERT_EQ(m.rows.size(), 1u);
  EXPECT_EQ(m.rows[0].threads, 1);
  EXPECT_NEAR(m.rows[0].samples_per_s * m.rows[0].step_ms / 1e3, 4.0, 1e-9);  // samples/s is batch / step time
  ASSERT_FALSE(m.profile.empty());
  bool has_linear = false;
  for (size_t i = 0; i < m.profile.size(); ++i) {
    EXPECT_EQ(m.profile[i].calls % 3, 0) << m.profile[i].op;  // three identical steps
    if (i > 0) {
      EXPECT_GE(m.profile[i - 1].forward_ms + m.profile[i - 1].backward_ms, m.profile[i].forward_ms + m.profile[i].backward_ms);
    }
    has_linear |= m.profile[i].op == "linear";
  }
  EXPECT_TRUE(has_linear);
  // Model FLOPs: the GEMMs scale with the batch (all but a few hundred FLOPs of batch-independent
  // ones), so twice the batch is twice the FLOPs; the peak fraction is those FLOPs per second over the
  // measured peak.
  EXPECT_GT(m.step_flops, 0);
  EXPECT_NEAR(m.rows[0].peak_fraction, m.step_flops / (m.rows[0].step_ms * 1e-3) * 1e-9 / peak_for_threads(1), 1e-9);
  o.profile = false;
  o.batch = 8;
  o.load = true;  // and the same rows again beside a busy core
  const ModelBench twice = run_model_bench(o);
  EXPECT_NEAR(twice.step_flops, 2 * m.step_flops, 1e-5 * m.step_flops);
  ASSERT_EQ(twice.rows.size(), 2u);
  EXPECT_EQ(twice.rows[1].impl, twice.rows[0].impl + ", one core busy");
  o.batch = 4;
  o.load = false;
  o.shards = 5;
  EXPECT_NE(error_of([&] { run_model_bench(o); }).find("--shards 5"), std::string::npos);
}

TEST(BenchPlan, MedianAndP99OfEveryCallOnARandomModel) {
  PlanBenchOptions o;
  o.config = kTiny;
  o.calls = 3;
  o.threads = {1, 2};
  const PlanBench p = run_plan_bench(o);
  EXPECT_EQ(p.what, kTiny);
  EXPECT_EQ(p.anchors, 10);
  EXPECT_EQ(p.steps, 2);  // the paper's sampler
  EXPECT_GE(p.paths, 1);
  ASSERT_EQ(p.rows.size(), 2u);
  for (const PlanRow& r : p.rows) {
    EXPECT_GT(r.median_ms, 0);
    EXPECT_LE(r.median_ms, r.p99_ms);
  }
  o.model = "models/tddm-world";
  EXPECT_NE(error_of([&] { run_plan_bench(o); }).find("give --model DIR or --config"), std::string::npos);
}

// The busy core of --load: a child process of ours, running, while the object lives; gone after.
int running_children() {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    std::ifstream in(e.path() / "stat");
    std::string pid, comm, state;
    long ppid = 0;
    if (in >> pid >> comm >> state >> ppid && ppid == long(getpid()) && state == "R") ++n;
  }
  return n;
}

TEST(BenchTiming, BusyCoreRunsAChildUntilItIsDestroyed) {
  const int before = running_children();
  {
    const BusyCore busy;
    EXPECT_EQ(running_children(), before + 1);
  }
  EXPECT_EQ(running_children(), before);
}

TEST(BenchPeak, FmaPeakAndGemmRowsPerThreadCount) {
  const PeakAssumption a = assumed_peak();
  EXPECT_GE(a.lanes, 1);
  EXPECT_GT(a.ghz, 0);
  EXPECT_NEAR(a.gflops_per_core(), a.lanes * a.fma_units * 2.0 * a.ghz, 1e-12);
  const PeakBench b = run_peak_bench({1}, kQuick);
  ASSERT_EQ(b.measured.size(), 1u);
  EXPECT_GT(b.measured[0], 0);
  ASSERT_FALSE(b.gemm.empty());
  for (const GemmRow& r : b.gemm) EXPECT_GT(r.gflops, 0) << r.backend << " " << r.shape;
  // Eigen's product and ag::gemm (register tiles, the chosen library) at every shape.
  const auto rows_of = [&](const std::string& backend) {
    return std::count_if(b.gemm.begin(), b.gemm.end(), [&](const GemmRow& r) { return r.backend == backend; });
  };
  EXPECT_EQ(rows_of("eigen"), rows_of("ag::gemm"));
  EXPECT_EQ(rows_of("eigen") * 2, std::ptrdiff_t(b.gemm.size()));
}

TEST(BenchPlanners, PlannerSpecsSplitNameAndSettings) {
  const PlannerSpec p = parse_planner_spec("tddm-hybrid:anchors=10;lateral_offsets=[0.0,-1.0,1.0]");
  EXPECT_EQ(p.name, "tddm-hybrid");
  EXPECT_EQ(p.overrides, (std::vector<std::string>{"anchors=10", "lateral_offsets=[0.0,-1.0,1.0]"}));
  EXPECT_TRUE(parse_planner_spec("idm").overrides.empty());
  EXPECT_NE(error_of([] { parse_planner_spec(":anchors=10"); }).find("no planner name"), std::string::npos);
}

TEST(BenchPlanners, TimesEveryPlanningCallAndPassesPlansThrough) {
  const data::Scenario s = data::make_grid_scenario({});
  sim::ConstantVelocityPlanner plain;
  const sim::SimRun expected = sim::simulate(s, plain);
  TimedPlanner timed(std::make_unique<sim::ConstantVelocityPlanner>());
  const sim::SimRun got = sim::simulate(s, timed);
  EXPECT_EQ(int64_t(timed.call_ms().size()), sim::simulated_steps(s));
  ASSERT_EQ(got.log.steps(), expected.log.steps());
  for (size_t i = 0; i < got.log.steps(); ++i) {
    EXPECT_EQ(got.log.ego[i].x, expected.log.ego[i].x);
    EXPECT_EQ(got.log.ego[i].y, expected.log.ego[i].y);
  }

  const std::string path = temp_path("planners.h5");
  {
    data::ScenarioWriter w(path);
    for (uint64_t seed : {1, 2}) {
      data::GridScenarioSpec spec;
      spec.seed = seed;
      w.add(data::make_grid_scenario(spec));
    }
    w.close();
  }
  PlannersBenchOptions o;
  o.scenarios = path;
  o.planners = {"constant-velocity", "idm"};
  o.count = 5;  // more than the file holds: all of it
  o.threads = {1, 2};
  const PlannersBench b = run_planners_bench(o);
  EXPECT_EQ(b.scenarios, 2u);
  ASSERT_EQ(b.rows.size(), 4u);  // each planner at each thread count
  EXPECT_EQ(b.rows[0].threads, 1);
  EXPECT_EQ(b.rows[3].threads, 2);
  const data::ScenarioFile file(path);
  const size_t calls = size_t(sim::simulated_steps(file.read(0)) + sim::simulated_steps(file.read(1)));
  for (const PlannerRow& r : b.rows) {
    EXPECT_EQ(r.calls, calls) << r.planner;
    EXPECT_LE(r.median_ms, r.p99_ms);
  }
  EXPECT_EQ(b.rows[1].planner, "idm");
  EXPECT_EQ(b.rows[3].planner, "idm");
  o.planners = {"idm:no_such_key=1"};
  EXPECT_NE(error_of([&] { run_planners_bench(o); }).find("no_such_key"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(BenchData, FiguresForTheBuilderTheFileAndEachLoaderSetting) {
  DataBenchOptions o;
  o.scenarios = 2;
  o.io_scenarios = 3;
  o.batch = 8;
  o.batches = 2;
  o.workers = {1, 2};
  o.modes = {"raw"};
  o.timing = kQuick;
  const DataBench d = run_data_bench(o);
  EXPECT_EQ(d.build_scene.lanes, 288u);
  EXPECT_GT(d.build_scene.us_per_call, 0);
  EXPECT_EQ(d.scenario_io.written, 3);
  EXPECT_GT(d.scenario_io.kb_each, 0);
  EXPECT_EQ(d.loaded, "grid scenes");
  EXPECT_GT(d.samples, 0);
  ASSERT_EQ(d.loader.size(), 2u);
  EXPECT_EQ(d.loader[1].workers, 2);
  for (const LoaderRow& r : d.loader) {
    EXPECT_EQ(r.mode, "raw");
    EXPECT_GT(r.samples_per_s, 0);
    EXPECT_GE(r.in_hdf5, 0);
    EXPECT_LE(r.in_hdf5, 1);
  }
  const LoaderRow half_locked{"raw", 2, 0, 0, 0.5};
  EXPECT_DOUBLE_EQ(half_locked.max_gain(2), 1.0 / (0.5 + 0.25));
  o.modes = {"mmap"};
  EXPECT_NE(error_of([&] { run_data_bench(o); }).find("'mmap' is neither raw nor hdf5"), std::string::npos);
}

TEST(BenchReference, RunsTheScriptWithAnArgvNeverThroughAShell) {
  const std::filesystem::path dir = temp_path("reference");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "echo_args.py") << "import json, sys\n"
                                         "out = sys.argv[sys.argv.index('--out') + 1]\n"
                                         "json.dump({'args': sys.argv[1:]}, open(out, 'w'))\n";
  std::ofstream(dir / "fails.py") << "import sys\nsys.exit(3)\n";
  ::setenv("TDDM_REFERENCE_DIR", dir.c_str(), 1);
  ::setenv("TDDM_PYTHON", "python3", 1);
  const std::string marker = (dir / "ran").string();
  const std::string hostile = "my model; touch " + marker + "; echo";  // a path a shell would split and run
  const json j = run_reference("echo_args.py", {"--config", hostile}, "bench test");
  const auto args = j["args"].get<std::vector<std::string>>();
  ASSERT_EQ(args.size(), 4u);
  EXPECT_EQ(args[0], "--config");
  EXPECT_EQ(args[1], hostile);
  EXPECT_EQ(args[2], "--out");
  EXPECT_FALSE(std::filesystem::exists(marker));
  EXPECT_FALSE(std::filesystem::exists(args[3]));  // the result file is removed once read
  EXPECT_NE(error_of([] { run_reference("fails.py", {}, "bench test"); }).find("bench test: the reference script fails.py failed (is torch"),
            std::string::npos);
  EXPECT_NE(error_of([] { run_reference("fails.py", {}, "bench test", "onnxruntime installed?"); }).find("(is onnxruntime installed?)"),
            std::string::npos);
  EXPECT_NE(error_of([] { run_reference("missing.py", {}, "bench test"); }).find("missing.py: no such reference script"),
            std::string::npos);
  ::unsetenv("TDDM_REFERENCE_DIR");
  ::unsetenv("TDDM_PYTHON");
  std::filesystem::remove_all(dir);
}
