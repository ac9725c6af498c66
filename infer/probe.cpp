#include "infer/probe.h"

#include <cstdio>
#include <sstream>

#include "data/augment.h"

namespace tddm::infer {

ShiftProbe lateral_shift_probe(TddmPlanner& planner, const std::vector<data::SceneSample>& samples, double shift) {
  ShiftProbe probe;
  probe.shift = shift;
  constexpr int kAt[3] = {19, 39, 79};  // waypoints at 2, 4 and 8 s
  for (const data::SceneSample& s : samples) {
    const std::vector<data::Pose> base = planner.plan_sample(s).plan;
    data::SceneSample moved = s;
    data::reexpress(moved, 0.0, -shift, 0.0);  // the frame's origin moves right: everything moves left
    const std::vector<data::Pose> shifted = planner.plan_sample(moved).plan;
    for (const std::string& key : {std::string("all"), s.scenario_type}) {
      ShiftResponse& r = probe.by_type[key];
      ++r.count;
      for (int k = 0; k < 3; ++k) r.dy[k] += shifted[size_t(kAt[k])].y - base[size_t(kAt[k])].y;
    }
  }
  for (auto& [type, r] : probe.by_type)
    for (double& d : r.dy) d /= std::max(1, r.count);
  return probe;
}

std::string ShiftProbe::markdown() const {
  std::ostringstream o;
  char buf[256];
  std::snprintf(buf, sizeof buf, "Every scene element moved %.2f m to the left; the plan's mean lateral displacement:\n\n", shift);
  o << buf << "| type | samples | dy at 2 s | dy at 4 s | dy at 8 s | dy(8 s) / shift |\n|---|---|---|---|---|---|\n";
  for (const auto& [type, r] : by_type) {
    std::snprintf(buf, sizeof buf, "| %s | %d | %.3f | %.3f | %.3f | %.2f |\n", type.c_str(), r.count, r.dy[0], r.dy[1], r.dy[2],
                  shift != 0 ? r.dy[2] / shift : 0.0);
    o << buf;
  }
  return o.str();
}

}  // namespace tddm::infer
