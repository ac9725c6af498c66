#include "data/augment.h"

#include <algorithm>
#include <cmath>

#include "data/geometry.h"

namespace tddm::data {

namespace {

constexpr double kDt = 0.1;

bool all_zero(const float* row, int n) {
  for (int i = 0; i < n; ++i)
    if (row[i] != 0.0f) return false;
  return true;
}

struct Move {
  double x, y, c, s, heading;  // the new origin in the old frame
  void point(float* p) const {
    const double dx = p[0] - x, dy = p[1] - y;
    p[0] = float(c * dx + s * dy), p[1] = float(-s * dx + c * dy);
  }
  void vector(float* v) const {
    const double a = v[0], b = v[1];
    v[0] = float(c * a + s * b), v[1] = float(-s * a + c * b);
  }
  void angle(float* h) const { *h = float(wrap_angle(*h - heading)); }
};

// Applies f to every row of `cols` floats that is not all zero (padding stays padding).
template <class F>
void each_row(std::vector<float>& v, int cols, F f) {
  for (size_t r = 0; r + size_t(cols) <= v.size(); r += size_t(cols))
    if (!all_zero(&v[r], cols)) f(&v[r]);
}

void move_lanes(std::vector<float>& lanes, const Move& m) {
  each_row(lanes, kLaneCols, [&](float* p) {
    m.point(p), m.vector(p + 2), m.vector(p + 4), m.vector(p + 6);
  });
}

// One axis of the quintic matching position, velocity and acceleration at 0 and T.
struct Quintic {
  double a[6];
  Quintic(double p0, double v0, double a0, double p1, double v1, double a1, double T) {
    const double d = p1 - p0, T2 = T * T, T3 = T2 * T, T4 = T3 * T, T5 = T4 * T;
    a[0] = p0, a[1] = v0, a[2] = 0.5 * a0;
    a[3] = (20 * d - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / (2 * T3);
    a[4] = (-30 * d + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / (2 * T4);
    a[5] = (12 * d - 6 * (v1 + v0) * T + (a1 - a0) * T2) / (2 * T5);
  }
  double at(double t) const { return a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * (a[4] + t * a[5])))); }
  double rate(double t) const { return a[1] + t * (2 * a[2] + t * (3 * a[3] + t * (4 * a[4] + t * 5 * a[5]))); }
};

// Replaces the first r future poses by the quintic from the ego's new state to the pose at index r.
void refine_future(SceneSample& s, int r) {
  float* f = s.ego_agent_future.data();
  const float* e = s.ego_current_state.data();
  auto p = [&](int k, int c) { return double(f[3 * k + c]); };
  const double T = (r + 1) * kDt;
  const double vx1 = (p(r + 1, 0) - p(r - 1, 0)) / (2 * kDt), vy1 = (p(r + 1, 1) - p(r - 1, 1)) / (2 * kDt);
  const double ax1 = (p(r + 1, 0) - 2 * p(r, 0) + p(r - 1, 0)) / (kDt * kDt);
  const double ay1 = (p(r + 1, 1) - 2 * p(r, 1) + p(r - 1, 1)) / (kDt * kDt);
  const Quintic qx(0, e[4], e[6], p(r, 0), vx1, ax1, T), qy(0, e[5], e[7], p(r, 1), vy1, ay1, T);
  const double end_heading = p(r, 2);
  for (int k = 0; k < r; ++k) {
    const double t = (k + 1) * kDt;
    const double vx = qx.rate(t), vy = qy.rate(t);
    f[3 * k] = float(qx.at(t)), f[3 * k + 1] = float(qy.at(t));
    // Along the velocity when moving; else turn evenly towards the pose at 2.1 s.
    f[3 * k + 2] = float(std::hypot(vx, vy) > 0.2 ? std::atan2(vy, vx) : end_heading * t / T);
  }
}

}  // namespace

void reexpress(SceneSample& s, double x, double y, double heading) {
  const Move m{x, y, std::cos(heading), std::sin(heading), heading};
  each_row(s.ego_agent_past, kEgoPastCols, [&](float* p) { m.point(p), m.vector(p + 2), m.vector(p + 4); });
  // The ego's own future has no padding: a standing ego's poses are legitimately all zero.
  for (size_t k = 0; k < s.ego_agent_future.size(); k += 3) m.point(&s.ego_agent_future[k]), m.angle(&s.ego_agent_future[k + 2]);
  each_row(s.neighbor_agents_past, kAgentCols, [&](float* p) { m.point(p), m.vector(p + 2), m.vector(p + 4); });
  each_row(s.neighbor_agents_future, 3, [&](float* p) { m.point(p), m.angle(p + 2); });
  each_row(s.static_objects, kStaticCols, [&](float* p) { m.point(p), m.vector(p + 2); });
  move_lanes(s.lanes, m);
  move_lanes(s.route_lanes, m);
}

bool perturb_state(SceneSample& s, const AugmentOptions& opt, Rng& rng) {
  const double u = rng.uniform();
  std::array<double, 7> noise;
  for (int i = 0; i < 7; ++i) noise[i] = rng.uniform(-opt.half_width[i], opt.half_width[i]);
  float* e = s.ego_current_state.data();
  if (!opt.enabled || u >= opt.probability || std::abs(e[4]) < opt.min_speed) return false;
  reexpress(s, noise[0], noise[1], noise[2]);
  e[0] = 0, e[1] = 0, e[2] = 1, e[3] = 0;
  e[4] = float(std::max(0.0, e[4] + noise[3]));
  e[5] = float(e[5] + noise[4]);
  e[6] = float(e[6] + noise[5]);
  e[7] = float(e[7] + noise[6]);
  if (opt.refine_frames > 0 && opt.refine_frames + 1 < kFuture) refine_future(s, opt.refine_frames);
  return true;
}

bool drop_ego_state(SceneSample& s, const AugmentOptions& opt, Rng& rng) {
  if (opt.state_dropout <= 0 || rng.uniform() >= opt.state_dropout) return false;
  std::fill(s.ego_current_state.begin() + 4, s.ego_current_state.begin() + 10, 0.0f);
  return true;
}

}  // namespace tddm::data
