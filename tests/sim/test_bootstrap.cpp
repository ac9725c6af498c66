// Bootstrap intervals of closed-loop scores: they bracket the mean, shrink like 1/sqrt(n), are the
// same on every call, and reach the summaries overall and per type.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/bootstrap.h"
#include "sim/evaluate.h"
#include "util/rng.h"

using namespace tddm::sim;

namespace {

std::vector<double> draws(size_t n, uint64_t seed) {
  tddm::Rng rng(seed);
  std::vector<double> v(n);
  for (double& x : v) x = rng.bernoulli(0.7) ? 100.0 : 100.0 * rng.uniform();  // scores pile up at 100
  return v;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

double sd(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size()));
}

}  // namespace

TEST(Bootstrap, BracketsTheMeanWithTheNormalWidth) {
  for (size_t n : {100u, 400u}) {
    const auto v = draws(n, 7);
    const auto ci = bootstrap_mean_ci(v);
    EXPECT_LT(ci[0], mean(v));
    EXPECT_GT(ci[1], mean(v));
    const double normal_width = 2 * 1.96 * sd(v) / std::sqrt(double(n));
    EXPECT_NEAR(ci[1] - ci[0], normal_width, 0.15 * normal_width) << "n = " << n;
  }
}

TEST(Bootstrap, DeterministicAndDegenerateCases) {
  const auto v = draws(50, 3);
  EXPECT_EQ(bootstrap_mean_ci(v), bootstrap_mean_ci(v));
  const auto one = bootstrap_mean_ci({42.0});
  EXPECT_DOUBLE_EQ(one[0], 42.0);
  EXPECT_DOUBLE_EQ(one[1], 42.0);
  const auto same = bootstrap_mean_ci(std::vector<double>(30, 80.0));
  EXPECT_DOUBLE_EQ(same[0], 80.0);
  EXPECT_DOUBLE_EQ(same[1], 80.0);
  EXPECT_EQ(bootstrap_mean_ci({}), (std::array<double, 2>{0.0, 0.0}));
  BootstrapOptions other;
  other.seed = 99;
  EXPECT_NE(bootstrap_mean_ci(v), bootstrap_mean_ci(v, other));  // the seed is what fixes it
}

TEST(Bootstrap, SummariesCarryIntervalsOverallAndPerType) {
  std::vector<ScenarioResult> results;
  const auto v = draws(60, 11);
  for (size_t i = 0; i < v.size(); ++i) {
    ScenarioResult r;
    r.index = i;
    r.type = i % 2 ? "starting_left_turn" : "changing_lane";
    r.metrics.score = v[i] / 100.0;
    results.push_back(r);
  }
  const Summary s = summarize(results);
  EXPECT_LE(s.score_ci95[0], s.score);
  EXPECT_GE(s.score_ci95[1], s.score);
  EXPECT_GT(s.score_ci95[1] - s.score_ci95[0], 1.0);
  ASSERT_EQ(s.types.size(), 2u);
  for (const auto& t : s.types) {
    EXPECT_LE(t.score_ci95[0], t.score);
    EXPECT_GE(t.score_ci95[1], t.score);
    EXPECT_GT(t.score_ci95[1] - t.score_ci95[0], s.score_ci95[1] - s.score_ci95[0]);  // 30 scenarios, not 60
  }
  const auto j = summary_to_json(s, "x", SimMode::NonReactive);
  EXPECT_DOUBLE_EQ(j["score_ci95"][0].get<double>(), s.score_ci95[0]);
  for (const auto& t : s.types) EXPECT_DOUBLE_EQ(j["types"][t.type]["score_ci95"][1].get<double>(), t.score_ci95[1]);
  EXPECT_NE(summary_to_markdown(s, "x", SimMode::NonReactive).find("95 % bootstrap interval"), std::string::npos);
}
