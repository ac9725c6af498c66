#include "sim/proposals.h"

#include <algorithm>
#include <cmath>

#include "util/error.h"

namespace tddm::sim {

namespace {

// The plan's poses after the ego's pose, with their cumulative arc lengths.
struct Polyline {
  std::vector<data::Pose> poses;
  std::vector<double> s;

  // The pose at arc length `at` (linear between points; straight on past the end).
  data::Pose at(double at) const {
    if (at >= s.back()) {
      const data::Pose& last = poses.back();
      const double extra = at - s.back();
      return {last.x + extra * std::cos(last.heading), last.y + extra * std::sin(last.heading), last.heading};
    }
    const size_t i = size_t(std::upper_bound(s.begin(), s.end(), at) - s.begin());  // s[i-1] <= at < s[i]
    const double span = s[i] - s[i - 1], u = span > 0 ? (at - s[i - 1]) / span : 0.0;
    const data::Pose &a = poses[i - 1], &b = poses[i];
    const double dh = data::wrap_angle(b.heading - a.heading);
    return {a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), data::wrap_angle(a.heading + u * dh)};
  }
};

Polyline polyline_from(const Trajectory& plan, const data::Pose& ego_now) {
  Polyline line;
  line.poses.push_back(ego_now);
  line.s.push_back(0.0);
  for (const data::Pose& p : plan.poses) {
    line.s.push_back(line.s.back() + std::hypot(p.x - line.poses.back().x, p.y - line.poses.back().y));
    line.poses.push_back(p);
  }
  return line;
}

}  // namespace

Trajectory widen_proposal(const Trajectory& plan, const data::Pose& ego_now, double lateral, double speed_factor) {
  TDDM_CHECK(speed_factor > 0, "widen_proposal: speed_factor must be > 0, got ", speed_factor);
  if (lateral == 0.0 && speed_factor == 1.0) return plan;
  const Polyline line = polyline_from(plan, ego_now);
  Trajectory out;
  out.t = plan.t;
  for (size_t k = 0; k < plan.poses.size(); ++k) {
    data::Pose p = speed_factor == 1.0 ? plan.poses[k] : line.at(speed_factor * line.s[k + 1]);
    p.x -= lateral * std::sin(p.heading);
    p.y += lateral * std::cos(p.heading);
    out.poses.push_back(p);
  }
  return out;
}

Trajectory limit_acceleration(const Trajectory& plan, const data::Pose& ego_now, double speed, double accel_max,
                              double decel_max) {
  TDDM_CHECK(accel_max > 0 && decel_max > 0, "limit_acceleration: limits must be > 0");
  const Polyline line = polyline_from(plan, ego_now);
  Trajectory out;
  out.t = plan.t;
  double s = 0, v = std::max(0.0, speed), t_prev = 0;
  bool changed = false;
  for (size_t k = 0; k < plan.poses.size(); ++k) {
    const double dt = plan.t[k] - t_prev;
    t_prev = plan.t[k];
    // The plan's own speed over this step (not a catch-up to its position, which would overspeed
    // after a clamped start), clamped to what the limits allow from v.
    const double wanted = dt > 0 ? (line.s[k + 1] - line.s[k]) / dt : 0.0;
    const double lo = std::max(0.0, v - decel_max * dt), hi = v + accel_max * dt;
    const double v_next = std::clamp(wanted, lo, hi);
    changed = changed || v_next != wanted;
    s += v_next * dt;
    v = v_next;
    out.poses.push_back(line.at(s));
  }
  return changed ? out : plan;
}

Trajectory retime_along(const Trajectory& plan, const data::Pose& ego_now, const std::vector<double>& t,
                        const std::vector<double>& s) {
  TDDM_CHECK(t.size() == s.size() && !t.empty(), "retime_along: ", t.size(), " times for ", s.size(), " arc lengths");
  TDDM_CHECK(!plan.poses.empty(), "retime_along: an empty plan");
  const Polyline line = polyline_from(plan, ego_now);
  Trajectory out;
  for (size_t k = 1; k < t.size(); ++k) {
    out.t.push_back(t[k]);
    out.poses.push_back(line.at(std::max(0.0, s[k])));
  }
  return out;
}

double path_length(const Trajectory& plan, const data::Pose& ego_now) {
  return plan.poses.empty() ? 0.0 : polyline_from(plan, ego_now).s.back();
}

}  // namespace tddm::sim
