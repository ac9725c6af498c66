// Diffusion Planner's state perturbation (appendix A.6), applied to raw samples before normalization.
// With probability 0.5, when the ego drives forward at >= 2 m/s: uniform noise on the ego's
// (x, y, yaw, vx, vy, ax, ay) with half-widths (0, 0.75, 0.35, 1, 0.5, 0.2, 0.1), vx clamped >= 0;
// every tensor is re-expressed in the perturbed ego frame (padding rows stay zero); the first 2 s of
// ego_agent_future are replaced by a quintic from the perturbed state to the ground-truth pose at
// 2.1 s (position, velocity and acceleration matched; velocity and acceleration at 2.1 s by central
// differences of the ground truth), headings along the quintic's velocity.
// Choices: the perturbed vx, vy, ax, ay are the ego's body-frame values in its new frame; steering
// and yaw rate are kept.
#pragma once
#include <array>

#include "data/scene.h"
#include "util/rng.h"

namespace tddm::data {

constexpr double kMaxRetimeFactor = 2.0;

struct AugmentOptions {
  bool enabled = false;
  double probability = 0.5;
  double min_speed = 2.0;  // m/s, on the current vx
  std::array<double, 7> half_width = {0.0, 0.75, 0.35, 1.0, 0.5, 0.2, 0.1};  // x, y, yaw, vx, vy, ax, ay
  int refine_frames = 20;  // future frames replaced (t = 0.1 ... 2.0 s); the quintic ends at the next one
  // PlanTF's state dropout: the probability that a training sample's ego kinematics (vx, vy, ax, ay,
  // steering, yaw rate) are zeroed, so a model with the ego-state token cannot lean on them alone
  // (the copy-the-past shortcut). Independent of `enabled`; 0 = off (and no draw).
  double state_dropout = 0.0;
  // Speed re-timing: the probability that a training sample (ego vx >= retime_min_speed) starts at vx
  // times a factor drawn from retime_factor and follows the expert's path with the expert's speed
  // profile plus a gap that closes at retime_accel m/s^2 (factor < 1: slower than the expert) or
  // retime_decel m/s^2 (factor > 1: faster, ending gap^2 / (2 decel) metres ahead). In the generated
  // world the expert's speed is nearly a function of the scene (limits, traffic), so without it a
  // model learns to ignore its own speed; with factors below 1 only, it learns that a speed above
  // the scene's never happens (recorded scenes: experiments/results/realdata.md). Independent of
  // `enabled`; 0 = off (and no draw).
  double speed_retime = 0.0;
  std::array<double, 2> retime_factor = {0.0, 1.0};  // 0 <= low <= high <= kMaxRetimeFactor
  double retime_accel = 1.5;
  double retime_decel = 3.0;
  double retime_min_speed = 2.0;  // m/s on the current vx: slower samples are not re-timed
  // Speed-limit dropout: the probability that a training sample's limits (lanes and route lanes) are
  // all unknown (0, has_speed_limit 0), as on recorded data without posted limits. 0 = off (no draw).
  double limit_dropout = 0.0;
};

// Whether any of the augmentations below draws from the loader's random stream.
inline bool uses_rng(const AugmentOptions& o) {
  return o.enabled || o.state_dropout > 0 || o.speed_retime > 0 || o.limit_dropout > 0;
}

// Draws from rng (always the same number of draws, perturbed or not) and perturbs s in place;
// returns whether it did.
bool perturb_state(SceneSample& s, const AugmentOptions& opt, Rng& rng);

// The rigid change of frame used by perturb_state: moves every non-padding row of every key into the
// frame whose origin is `origin` (x, y, heading in the current ego frame). Exposed for tests.
void reexpress(SceneSample& s, double x, double y, double heading);

// State dropout: with probability opt.state_dropout zeroes ego_current_state[4..9]; one draw when
// state_dropout > 0, none otherwise (so runs without it keep their random streams). Returns whether it did.
bool drop_ego_state(SceneSample& s, const AugmentOptions& opt, Rng& rng);

// What a model may see of every sample, in training and in inference alike (unlike the random
// augmentations above): part of the model's configuration (nn ModelConfig::input_rules()).
struct InputRules {
  // Below this speed (m/s) the ego's kinematics ego_current_state[4..9] are zeroed, as state dropout
  // zeroes them: slow and standing look alike, so the plan cannot copy a creep. 0: never.
  double ego_state_min_speed = 0.0;
  // Whether ego_current_state[1..3], (y, cos, sin) of the ego in its own frame and so always (0, 1, 0),
  // carry the ego's pose relative to the route instead (route_pose below): its lateral offset from
  // the nearest route-lane centreline in metres (clamped to +-kRoutePoseMaxOffset) and the cos / sin
  // of that lane's heading in the ego frame. Written after normalization, so one metre is one unit:
  // with positions divided by 20 m the network cannot read where in its lane the ego stands
  // (experiments/results/diagnosis.md, section 2). Not hidden by ego_state_min_speed or state dropout.
  bool ego_route_pose = false;
};

constexpr double kRoutePoseMaxOffset = 4.0;     // m
constexpr double kRoutePoseMaxDistance = 8.0;  // m: no route-lane segment nearer than this, no pose

// The ego (the origin of the raw sample's frame) relative to the nearest route-lane centreline
// segment: signed lateral offset (m, positive when the ego is left of the centreline) and the
// segment's heading in the ego frame. found = false (offset 0, heading 0) without a segment within
// kRoutePoseMaxDistance.
struct RoutePose {
  double offset = 0.0, heading = 0.0;
  bool found = false;
};
RoutePose route_pose(const SceneSample& s);

// Applies rules.ego_state_min_speed to s; returns whether it hid the state.
bool hide_slow_ego_state(SceneSample& s, double min_speed);

// Speed re-timing (see AugmentOptions::speed_retime): the new future keeps the expert's poses' path
// (every point on the polyline origin -> future poses, continued straight past the last pose). A
// slower start never runs ahead of the expert along it. Draws twice when speed_retime > 0, never
// otherwise. Returns whether it re-timed.
bool retime_speed(SceneSample& s, const AugmentOptions& opt, Rng& rng);
// The same with a given factor (tests): the ego starts at factor * vx; the gap closes at `accel`
// m/s^2 when factor < 1, at `decel` when factor > 1.
// Returns false, changing nothing, when a faster start would overrun an expert that slows below half
// the current speed within the gap's closing time and a second.
bool retime_speed_by(SceneSample& s, double factor, double accel, double decel = AugmentOptions{}.retime_decel);

// Speed-limit dropout: one draw when limit_dropout > 0, none otherwise. Returns whether it dropped.
bool drop_speed_limits(SceneSample& s, const AugmentOptions& opt, Rng& rng);

}  // namespace tddm::data
