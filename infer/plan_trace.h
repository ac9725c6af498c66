// `tddm plan --trace`: everything the PyTorch round trip (tools/load_in_pytorch.py) needs to replay one
// planning call: the normalized scene as the model saw it, the anchors, the noise, the kept anchors,
// the sampler's options and every model call (its input x, data estimate x0 and anchor logits).
#pragma once
#include <string>

#include "data/scene.h"
#include "infer/planner.h"

namespace tddm::infer {

// Layout: /scene/KEY [1, schema shape] for the model's seven inputs, /anchors [M, T, 4],
// /noise [paths, M, T, 4], /kept_anchor [paths], /final [T, 4], /calls/I/{x, x0 [rows, T, 4], logits
// [rows]}; attributes "sampler" (JSON) and "calls". Written to a temporary name and renamed.
void write_plan_trace(const TddmPlanner& planner, const data::SceneSample& raw, const PlanOutput& p, const std::string& path);

}  // namespace tddm::infer
