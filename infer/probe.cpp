#include "infer/probe.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "data/augment.h"

namespace tddm::infer {

ShiftProbe lateral_shift_probe(TddmPlanner& planner, const std::vector<data::SceneSample>& samples, double shift,
                               double rotate) {
  ShiftProbe probe;
  probe.shift = shift;
  probe.rotate = rotate;
  const double c = std::cos(rotate), sn = std::sin(rotate);
  constexpr int kAt[3] = {19, 39, 79};  // waypoints at 2, 4 and 8 s
  for (const data::SceneSample& s : samples) {
    const std::vector<data::Pose> base = planner.plan_sample(s).plan;
    data::SceneSample moved = s;
    // The frame moves right and turns clockwise: everything moves left and turns counter-clockwise.
    data::reexpress(moved, -shift * sn, -shift * c, -rotate);
    const std::vector<data::Pose> shifted = planner.plan_sample(moved).plan;
    for (const std::string& key : {std::string("all"), s.scenario_type}) {
      ShiftResponse& r = probe.by_type[key];
      ++r.count;
      for (int k = 0; k < 3; ++k) {
        const data::Pose& b = base[size_t(kAt[k])];
        r.dy[k] += shifted[size_t(kAt[k])].y - b.y;
        r.expected[k] += shift + sn * b.x + c * b.y - b.y;  // the base plan point, turned and shifted
      }
    }
  }
  for (auto& [type, r] : probe.by_type)
    for (int k = 0; k < 3; ++k) r.dy[k] /= std::max(1, r.count), r.expected[k] /= std::max(1, r.count);
  return probe;
}

std::string ShiftProbe::markdown() const {
  std::ostringstream o;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "Every scene element moved %.2f m to the left and turned %.1f degrees counter-clockwise about the ego; the "
                "plan's mean lateral displacement, and what a plan that moved with the scene would show:\n\n",
                shift, rotate * 180.0 / M_PI);
  o << buf << "| type | samples | dy at 2 s | dy at 4 s | dy at 8 s | expected at 8 s | followed at 8 s |\n"
    << "|---|---|---|---|---|---|---|\n";
  for (const auto& [type, r] : by_type) {
    std::snprintf(buf, sizeof buf, "| %s | %d | %.3f | %.3f | %.3f | %.3f | %.2f |\n", type.c_str(), r.count, r.dy[0], r.dy[1],
                  r.dy[2], r.expected[2], r.expected[2] != 0 ? r.dy[2] / r.expected[2] : 0.0);
    o << buf;
  }
  return o.str();
}

}  // namespace tddm::infer
