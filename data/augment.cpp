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

bool retime_speed_by(SceneSample& s, double factor, double accel, double decel) {
  float* f = s.ego_agent_future.data();
  float* e = s.ego_current_state.data();
  // The expert's path: origin then the 80 future poses; arc length at each, speeds between them.
  std::array<double, kFuture + 1> arc{}, heading{};
  for (int k = 1; k <= kFuture; ++k) {
    const float* p = f + 3 * (k - 1);
    const double px = k > 1 ? p[-3] : 0.0, py = k > 1 ? p[-2] : 0.0;
    arc[size_t(k)] = arc[size_t(k - 1)] + std::hypot(p[0] - px, p[1] - py);
    heading[size_t(k)] = heading[size_t(k - 1)] + wrap_angle(p[2] - heading[size_t(k - 1)]);  // unwrapped
  }
  const double v0 = e[4], gap0 = (factor - 1.0) * v0;  // < 0: the new start is slower, > 0: faster
  const double close_s = std::max(0.5, std::abs(gap0) / (gap0 < 0 ? accel : decel));  // closes linearly
  auto gap = [&](double t) { return gap0 * std::max(0.0, 1.0 - t / close_s); };
  // A faster start would overrun an expert that slows down to stop (a stop line, a red light, a
  // queue): such samples keep the expert's timing.
  if (gap0 > 0)
    for (int k = 1; k <= kFuture && (k - 1) * kDt < close_s + 1.0; ++k)
      if ((arc[size_t(k)] - arc[size_t(k - 1)]) / kDt < 0.5 * v0) return false;
  std::array<float, 3 * kFuture> out{};
  double s_new = 0.0, v_prev = std::max(0.0, v0 + gap0);
  size_t seg = 1;
  for (int k = 1; k <= kFuture; ++k) {
    const double v_expert = (arc[size_t(k)] - arc[size_t(k - 1)]) / kDt;
    const double v = std::max(0.0, v_expert + gap(k * kDt));
    s_new += 0.5 * (v_prev + v) * kDt;
    if (gap0 <= 0) s_new = std::min(s_new, arc[size_t(k)]);  // a slower start never leads the expert
    v_prev = v;
    float* o = &out[size_t(3 * (k - 1))];
    if (s_new > arc[kFuture]) {  // past the expert's last pose: straight on along its heading
      const float* last = f + 3 * (kFuture - 1);
      const double ahead = s_new - arc[kFuture];
      o[0] = float(last[0] + ahead * std::cos(last[2])), o[1] = float(last[1] + ahead * std::sin(last[2])), o[2] = last[2];
      continue;
    }
    while (seg < kFuture && arc[seg] < s_new) ++seg;  // s_new in (arc[seg - 1], arc[seg]]
    const double len = arc[seg] - arc[seg - 1], u = len > 1e-9 ? (s_new - arc[seg - 1]) / len : 1.0;
    // Between the segment's start (the origin or pose seg - 2) and its end (pose seg - 1).
    const double x0 = seg > 1 ? f[3 * (seg - 2)] : 0.0, y0 = seg > 1 ? f[3 * (seg - 2) + 1] : 0.0;
    const float* end = f + 3 * (seg - 1);
    o[0] = float(x0 + u * (end[0] - x0));
    o[1] = float(y0 + u * (end[1] - y0));
    o[2] = float(wrap_angle(heading[seg - 1] + u * (heading[seg] - heading[seg - 1])));
  }
  std::copy(out.begin(), out.end(), f);
  // The new current state: the factor's speed on the same path (same curvature, so the same
  // steering), accelerating (or braking) by the gap's closing rate more than the expert did.
  e[4] = float(std::max(0.0, v0 + gap0)), e[5] = float(e[5] * factor);
  e[6] = float(e[6] - gap0 / close_s), e[7] = float(e[7] * factor * factor);
  e[9] = float(e[9] * factor);
  return true;
}

bool retime_speed(SceneSample& s, const AugmentOptions& opt, Rng& rng) {
  if (opt.speed_retime <= 0) return false;
  const double u = rng.uniform(), factor = rng.uniform(opt.retime_factor[0], opt.retime_factor[1]);
  if (u >= opt.speed_retime || s.ego_current_state[4] < opt.retime_min_speed) return false;
  return retime_speed_by(s, factor, opt.retime_accel, opt.retime_decel);
}

bool drop_speed_limits(SceneSample& s, const AugmentOptions& opt, Rng& rng) {
  if (opt.limit_dropout <= 0 || rng.uniform() >= opt.limit_dropout) return false;
  for (auto* v : {&s.lanes_speed_limit, &s.route_lanes_speed_limit}) std::fill(v->begin(), v->end(), 0.0f);
  for (auto* v : {&s.lanes_has_speed_limit, &s.route_lanes_has_speed_limit}) std::fill(v->begin(), v->end(), 0);
  return true;
}

bool drop_ego_state(SceneSample& s, const AugmentOptions& opt, Rng& rng) {
  if (opt.state_dropout <= 0 || rng.uniform() >= opt.state_dropout) return false;
  std::fill(s.ego_current_state.begin() + 4, s.ego_current_state.begin() + 10, 0.0f);
  return true;
}

bool hide_slow_ego_state(SceneSample& s, double min_speed) {
  if (min_speed <= 0) return false;
  const double vx = s.ego_current_state[4], vy = s.ego_current_state[5];
  if (vx * vx + vy * vy >= min_speed * min_speed) return false;
  std::fill(s.ego_current_state.begin() + 4, s.ego_current_state.begin() + 10, 0.0f);
  return true;
}

// Segments p -> p + (dx, dy) of every valid route-lane point (padding rows are all zero; the last
// point's (dx, dy) is 0, so it is no segment).
RoutePose route_pose(const SceneSample& s) {
  RoutePose best;
  double best_d2 = kRoutePoseMaxDistance * kRoutePoseMaxDistance;
  const size_t points = s.route_lanes.size() / 12;
  for (size_t i = 0; i < points; ++i) {
    const float* f = &s.route_lanes[i * 12];
    const double px = f[0], py = f[1], dx = f[2], dy = f[3], len2 = dx * dx + dy * dy;
    if (len2 < 1e-8) continue;
    const double u = std::clamp(-(px * dx + py * dy) / len2, 0.0, 1.0);  // origin projected on the segment
    const double cx = px + u * dx, cy = py + u * dy, d2 = cx * cx + cy * cy;
    if (d2 >= best_d2) continue;
    best_d2 = d2;
    best.found = true;
    best.offset = (dx * (0 - py) - dy * (0 - px)) / std::sqrt(len2);  // cross(direction, origin - p)
    best.heading = std::atan2(dy, dx);
  }
  return best;
}

}  // namespace tddm::data
