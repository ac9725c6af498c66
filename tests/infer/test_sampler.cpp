// The sampler: DPM-Solver++ against a closed-form Gaussian case; pruning keeps the argmax and gathers
// the solver history; w = 1 gives the conditional path; asymmetric CFG off gives the unconditional
// path alone; fixed noise gives the same plan twice; an exported model folder reloads bit-exactly.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "data/scene.h"
#include "infer/planner.h"
#include "infer/sampler.h"
#include "infer/solver.h"
#include "nn/safetensors.h"
#include "nn/scene_buffers.h"
#include "util/error.h"
#include "util/files.h"
#include "util/rng.h"

using namespace tddm;
using namespace tddm::infer;
namespace fs = std::filesystem;

namespace {

nn::ModelConfig tiny_config() {
  nn::ModelConfig c;
  c.hidden = 16, c.heads = 2;
  c.encoder.mixer_depth = 1, c.encoder.fusion_depth = 1, c.encoder.agent_channels = 8, c.encoder.agent_tokens = 4;
  c.encoder.lane_channels = 8, c.encoder.lane_tokens = 4, c.encoder.dropout = 0;
  c.route.channels = 8, c.route.tokens = 4;
  c.decoder.depth = 1, c.decoder.anchors = 5, c.decoder.mlp_ratio = 2, c.decoder.time_freq_dim = 32;
  return c;
}

// Every parameter random (the zero-initialized ones too), so that scores and predictions differ.
void randomize(nn::TddmModel& m, uint64_t seed) {
  Rng rng(seed);
  for (float& v : m.params().store().values()) v = float(rng.normal(0, 0.3));
}

std::vector<float> random_anchors(int M, uint64_t seed) {
  Rng rng(seed);
  std::vector<float> a;
  for (int m = 0; m < M; ++m) {
    const double curve = rng.uniform(-0.02, 0.02), speed = rng.uniform(0.2, 1.0);
    for (int t = 0; t < 80; ++t) {
      const double h = curve * t;
      a.insert(a.end(), {float(-0.5 + speed * 0.02 * t), float(0.5 * curve * t * t * 0.02), float(std::cos(h)), float(std::sin(h))});
    }
  }
  return a;
}

struct Fixture {
  nn::TddmModel model{tiny_config()};
  std::vector<float> anchors = random_anchors(5, 3);
  nn::SceneBuffers scene = nn::random_scene(1, 6, 2, 10, 4);
  Fixture() { randomize(model, 9); }

  SampleTrace run(SamplerOptions o, const SamplerNoise& noise) {
    Sampler s(model, anchors, o);
    ag::Tape<float> tape;
    ag::NoGradGuard<float> guard(tape);
    nn::Context ctx{tape, model.params()};
    nn::Encoded enc = model.encode(ctx, scene.view());
    return s.sample(ctx, enc, model.precompute(ctx, enc), noise);
  }
};

double max_diff(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, double(std::abs(a[i] - b[i])));
  return d;
}

}  // namespace

// Data ~ N(mu, s^2) per coordinate: the exact x0 predictor is mu + alpha s^2 / (alpha^2 s^2 + sigma^2)
// (x - alpha mu), and the probability-flow ODE maps x_T to alpha_0 mu + sqrt(alpha_0^2 s^2 + sigma_0^2)
// (x_T - alpha_T mu) / sqrt(alpha_T^2 s^2 + sigma_T^2).
TEST(Solver, ReproducesTheClosedFormGaussianCase) {
  const nn::VpSchedule sched;
  const double mu = 0.7, s = 0.4, t_max = 1.0, t_min = 1e-3;
  const std::vector<float> xT = {-1.3f, 0.2f, 2.1f};
  auto x0 = [&](const std::vector<float>& x, double t) {
    const double a = sched.alpha(t), sg = sched.sigma(t);
    std::vector<float> out(x.size());
    for (size_t i = 0; i < x.size(); ++i) out[i] = float(mu + a * s * s / (a * a * s * s + sg * sg) * (x[i] - a * mu));
    return out;
  };
  auto exact = [&](float x) {
    const double aT = sched.alpha(t_max), sT = sched.sigma(t_max), a0 = sched.alpha(t_min), s0 = sched.sigma(t_min);
    return a0 * mu + std::sqrt(a0 * a0 * s * s + s0 * s0) * (x - aT * mu) / std::sqrt(aT * aT * s * s + sT * sT);
  };
  auto error = [&](int steps, int order) {
    const auto x = solve(sched, xT, x0, t_max, t_min, steps, order);
    double e = 0;
    for (size_t i = 0; i < x.size(); ++i) e = std::max(e, std::abs(x[i] - exact(xT[i])));
    return e;
  };
  // Converges to the exact solution, first order as h, second order as h^2.
  EXPECT_LT(error(200, 2), 2e-4);
  EXPECT_NEAR(error(100, 1) / error(200, 1), 2.0, 0.3);
  EXPECT_NEAR(error(100, 2) / error(200, 2), 4.0, 0.8);
  EXPECT_LT(error(20, 2), error(20, 1));  // second order beats first order at equal steps
  // The grid: logSNR-uniform from t_max to t_min.
  const auto g = logsnr_grid(sched, t_max, t_min, 4);
  ASSERT_EQ(g.size(), 5u);
  for (int i = 1; i < 4; ++i)
    EXPECT_NEAR(sched.lambda(g[i + 1]) - sched.lambda(g[i]), sched.lambda(g[1]) - sched.lambda(g[0]), 1e-9);
  EXPECT_NEAR(sched.t_of_lambda(sched.lambda(0.37)), 0.37, 1e-12);
}

TEST(Sampler, PruningKeepsTheArgmaxAndGathersHistory) {
  Fixture f;
  SamplerOptions o;
  o.steps = 3;
  const SamplerNoise noise = SamplerNoise::draw(1, 2, 5, 80);
  const SampleTrace tr = f.run(o, noise);
  ASSERT_EQ(tr.paths, 2);
  ASSERT_EQ(tr.calls.size(), 3u);
  const SamplerCall &c0 = tr.calls[0], &c1 = tr.calls[1], &c2 = tr.calls[2];
  EXPECT_EQ(c0.logits.size(), 10u);  // 2 paths x 5 anchors in one forward
  EXPECT_EQ(c1.logits.size(), 2u);   // one row per path afterwards
  const nn::VpSchedule sched;
  const auto grid = logsnr_grid(sched, o.t_max, o.t_min, o.steps);
  const int W = 320, G = 2, L = 20;
  for (int p = 0; p < 2; ++p) {
    const float* lg = &c0.logits[p * 5];
    EXPECT_EQ(c0.kept[p], int(std::max_element(lg, lg + 5) - lg)) << "path " << p;
    // Step 0 is first order from the kept row's state and prediction.
    const int k = c0.kept[p];
    std::vector<float> x(c0.x.begin() + (p * 5 + k) * W, c0.x.begin() + (p * 5 + k + 1) * W);
    const std::vector<float> x0a(c0.x0.begin() + (p * 5 + k) * W, c0.x0.begin() + (p * 5 + k + 1) * W);
    solver_update(sched, grid, 0, x, x0a);
    const std::vector<float> x0b(c1.x0.begin() + p * W, c1.x0.begin() + (p + 1) * W);
    for (int i = 0; i < W; ++i) {
      const bool far = p == 1 && (i / 4 / L) / 2 >= G / 2;
      const float held = c0.x[(p * 5 + k) * W + i];
      ASSERT_NEAR(c1.x[p * W + i], far ? held : x[i], 1e-5) << "path " << p << " value " << i;
    }
    // Step 1 is second order: it needs the previous prediction of the kept anchor (gathered history).
    solver_update(sched, grid, 1, x, solver_direction(sched, grid, 1, x0b, &x0a, 2));
    for (int i = 0; i < W; ++i) {
      const bool far = p == 1 && (i / 4 / L) / 2 >= G / 2;
      if (!far) {
        ASSERT_NEAR(c2.x[p * W + i], x[i], 1e-4) << "path " << p << " value " << i;
      }
    }
    // Timesteps: the conditional path's far-term groups at t_far on every call.
    EXPECT_FLOAT_EQ(c1.t_in[p * G + 1], p == 1 ? float(o.t_far) : float(grid[1]));
  }
}

TEST(Sampler, ScaleOneGivesTheConditionalPath) {
  Fixture f;
  SamplerOptions o;
  o.cfg_scale = 1.0;
  const SampleTrace tr = f.run(o, SamplerNoise::draw(2, 2, 5, 80));
  EXPECT_LT(max_diff(tr.final_traj, tr.path_traj[1]), 1e-6);  // u + 1 (c - u), rounded
  o.cfg_scale = 0.0;
  EXPECT_EQ(f.run(o, SamplerNoise::draw(2, 2, 5, 80)).final_traj, tr.path_traj[0]);
}

TEST(Sampler, AsymmetricCfgOffIsTheUnconditionalPathAlone) {
  Fixture f;
  const SamplerNoise noise = SamplerNoise::draw(3, 2, 5, 80);
  SamplerOptions on;
  const SampleTrace both = f.run(on, noise);
  SamplerOptions off;
  off.asymmetric_cfg = false;
  const SampleTrace one = f.run(off, noise);
  EXPECT_EQ(one.paths, 1);
  EXPECT_EQ(one.calls[0].logits.size(), 5u);
  EXPECT_EQ(one.final_traj, one.path_traj[0]);
  // Anchors are processed independently: the same unconditional path with or without the other one.
  EXPECT_EQ(one.kept_anchor[0], both.kept_anchor[0]);
  EXPECT_LT(max_diff(one.final_traj, both.path_traj[0]), 1e-5);
}

// "denoised": a path's final trajectory is its last data estimate D (the last x0 at first order, the
// multistep combination at second order; the conditional path's far part the clean anchor when
// far_term is "anchor"); "state" is the solver's state at t_min, which differs by the leftover noise.
TEST(Sampler, DenoisedFinalIsTheLastDataEstimate) {
  Fixture f;
  const SamplerNoise noise = SamplerNoise::draw(4, 2, 5, 80);
  const nn::VpSchedule sched;
  const int W = 320, L = 20;
  SamplerOptions o;
  o.order = 1, o.far_term = "anchor";
  const SampleTrace first = f.run(o, noise);
  const SamplerCall& last = first.calls.back();
  for (int i = 0; i < W; ++i) {
    ASSERT_EQ(first.path_traj[0][i], last.x0[i]) << i;
    const bool far = (i / 4 / L) / 2 >= 1;
    ASSERT_EQ(first.path_traj[1][i], far ? f.anchors[first.kept_anchor[1] * W + i] : last.x0[W + i]) << i;
  }
  o.order = 2, o.far_term = "prediction";
  const SampleTrace second = f.run(o, noise);
  const auto grid = logsnr_grid(sched, o.t_max, o.t_min, o.steps);
  const std::vector<float> x0a(second.calls[0].x0.begin() + second.kept_anchor[0] * W,
                               second.calls[0].x0.begin() + (second.kept_anchor[0] + 1) * W);
  const std::vector<float> x0b(second.calls[1].x0.begin(), second.calls[1].x0.begin() + W);
  EXPECT_LT(max_diff(second.path_traj[0], solver_direction(sched, grid, 1, x0b, &x0a, 2)), 1e-6);
  o.final = "state";
  const SampleTrace state = f.run(o, noise);
  const double gap = max_diff(state.path_traj[0], second.path_traj[0]);
  EXPECT_GT(gap, 1e-4);  // sigma(t_min) of the noise is left in the state
  EXPECT_LT(gap, 0.2);
}

TEST(SamplerOptions, AnUnknownFinalIsAnErrorNamingTheKey) {
  EXPECT_EQ(SamplerOptions::from_json({{"final", "state"}}, "model/config.json").final, "state");
  try {
    SamplerOptions::from_json({{"final", "clean"}}, "model/config.json");
    FAIL() << "final = clean was accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'final'"), std::string::npos) << what;
    EXPECT_NE(what.find("model/config.json"), std::string::npos) << what;
  }
}

namespace {
// A model folder with random weights (tddm export's layout).
std::string write_folder(Fixture& f, const std::string& name) {
  const std::string dir = (fs::temp_directory_path() / ("tddm_folder_" + std::to_string(::getpid()) + name)).string();
  make_dirs(dir);
  nn::save_safetensors(dir + "/model.safetensors", f.model.params().store(), {{"config", f.model.config().to_json().dump()}});
  write_text_atomic(dir + "/config.json", json{{"model", f.model.config().to_json()}, {"inference", json::object()}}.dump());
  data::NormStats::diffusion_planner().save(dir + "/stats.json");
  data::Anchors a;
  a.k = 5;
  a.sizes.assign(5, 1);
  for (int m = 0; m < 5; ++m)
    for (int t = 0; t < 80; ++t) a.metres.insert(a.metres.end(), {float(t * (m + 1) * 0.1), float(m - 2) * 0.01f * t, 1, 0});
  a.save(dir + "/anchors.h5");
  return dir;
}
}  // namespace

TEST(Planner, FixedNoiseGivesTheSamePlanTwiceAndFoldersReloadExactly) {
  Fixture f;
  const std::string dir = write_folder(f, "a");
  TddmPlanner planner(dir);
  EXPECT_EQ(planner.folder().model->params().store().values(), f.model.params().store().values());
  data::SceneSample s = data::SceneSample::zeros();
  s.ego_current_state = {0, 0, 1, 0, 8, 0, 0, 0, 0, 0};
  for (int p = 0; p < 20; ++p) s.lanes[p * 12] = float(p * 5), s.lanes[p * 12 + 2] = 5, s.lanes[p * 12 + 11] = 1;
  const PlanOutput a = planner.plan_sample(s), b = planner.plan_sample(s);
  ASSERT_EQ(a.plan.size(), 80u);
  for (size_t t = 0; t < 80; ++t) {
    EXPECT_EQ(a.plan[t].x, b.plan[t].x);
    EXPECT_EQ(a.plan[t].heading, b.plan[t].heading);
  }
  EXPECT_EQ(a.first_scores.size(), 10u);
  EXPECT_EQ(a.first_predictions.size(), 10u);
  // Overrides reach the sampler; unknown keys are errors naming them.
  TddmPlanner three(dir, {"inference.steps=3", "inference.cfg_scale=1.5"});
  EXPECT_EQ(three.folder().sampler.steps, 3);
  EXPECT_EQ(three.plan_sample(s).trace.calls.size(), 3u);
  try {
    TddmPlanner bad(dir, {"inference.stpes=3"});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stpes"), std::string::npos) << e.what();
  }
}

// keep = 0 (tddm-hybrid): every anchor goes on through every call, best scored first, and each one's
// final plan is what the pruned sampler gives for it when both paths keep that anchor (batched rows
// are independent); keep = K keeps the first K of those rows.
TEST(Sampler, WithoutPruningEveryAnchorIsSolvedAsThePrunedOneWouldBe) {
  Fixture f;
  const SamplerNoise noise = SamplerNoise::draw(5, 2, 5, 80);
  SamplerOptions pruned;
  pruned.shared_anchor = true;  // both paths keep one anchor: the fusion is per anchor, as without pruning
  const SampleTrace one = f.run(pruned, noise);
  SamplerOptions all = pruned;
  all.keep = 0;
  const SampleTrace every = f.run(all, noise);
  ASSERT_EQ(every.rows, 5);
  ASSERT_EQ(every.final_traj.size(), 5u * 320u);
  ASSERT_EQ(every.path_traj[1].size(), 5u * 320u);
  EXPECT_EQ(every.calls[1].logits.size(), 10u);  // 2 paths x 5 anchors on the second call too
  EXPECT_EQ(every.kept_anchor, one.kept_anchor);
  const int W = 320;
  // Rows best scored first on the conditional path.
  ASSERT_EQ(every.row_anchor.size(), 5u);
  const float* lg = &every.calls[0].logits[5];
  EXPECT_EQ(every.row_anchor[0], std::max_element(lg, lg + 5) - lg);
  for (int r = 1; r < 5; ++r) EXPECT_GE(lg[every.row_anchor[r - 1]], lg[every.row_anchor[r]]);
  const int j = int(std::find(every.row_anchor.begin(), every.row_anchor.end(), one.kept_anchor[0]) - every.row_anchor.begin());
  ASSERT_LT(j, 5);
  const std::vector<float> row(every.final_traj.begin() + j * W, every.final_traj.begin() + (j + 1) * W);
  EXPECT_LT(max_diff(row, one.final_traj), 1e-5);
  // The other anchors' plans differ from it (they are proposals of their own).
  const int other = (j + 1) % 5;
  const std::vector<float> row2(every.final_traj.begin() + other * W, every.final_traj.begin() + (other + 1) * W);
  EXPECT_GT(max_diff(row2, one.final_traj), 1e-3);
  // keep = 2: the first two of those rows.
  all.keep = 2;
  const SampleTrace two = f.run(all, noise);
  ASSERT_EQ(two.rows, 2);
  EXPECT_EQ(two.calls[1].logits.size(), 4u);
  EXPECT_LT(max_diff(two.final_traj, std::vector<float>(every.final_traj.begin(), every.final_traj.begin() + 2 * W)), 1e-5);
  EXPECT_EQ(SamplerOptions::from_json({{"keep", 0}}, "x").keep, 0);
}
