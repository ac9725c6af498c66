// Assembling samples into a SceneBatch (data/loader.h): used by the loader's workers and its
// synchronous get(), and by anyone who builds a batch from live samples (e.g. the planner).
#pragma once
#include "data/loader.h"

namespace tddm::data {

// A batch of `size` slots, every key allocated and zero.
SceneBatch empty_batch(int size);
// Writes raw sample s (consumed) into slot: the raw ego future, the normalized target trajectory,
// then every key normalized with stats, after the model's input rules (the same in training and
// inference: every path into a model passes here).
void put_sample(SceneBatch& b, int slot, SceneSample& s, const NormStats& stats, int64_t index, bool augmented,
                const InputRules& rules);

}  // namespace tddm::data
