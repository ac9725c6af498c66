// A decoder trained afresh on a pretrained encoder (config keys init_only and freeze): the ablation
// protocol of issue 15. init_only loads just the named parameters and leaves the rest at their fresh
// values; freeze keeps parameters at what init loaded through a whole run, weights and EMA alike.
#include <algorithm>

#include "infer/model_folder.h"
#include "tests/train/train_fixture.h"
#include "train/export.h"
#include "util/error.h"

namespace tddm::test {
namespace {

const std::vector<std::string> kEncoders = {"encoder.", "route_encoder."};

// A tiny model trained for a few steps and exported: the "pretrained" folder of every test here.
const std::string& pretrained_folder() {
  static const std::string folder = [] {
    const std::string run = fresh_dir("partial_base_run"), out = fresh_dir("partial_folder");
    train::Trainer t(train::train_config_from_json(tiny_run(10), "partial_base"), run_data({TrainData::get().scenes}), run, false);
    t.run();
    train::export_model_folder(run, out);
    return out;
  }();
  return folder;
}

// A cell of the protocol: init from the folder, load and freeze the encoders, the decoder's
// TD-AdaLN switched off (a decoder the folder was not trained with).
json cell(int64_t steps) {
  json j = tiny_run(steps);
  j["init"] = pretrained_folder();
  j["init_only"] = kEncoders;
  j["freeze"] = kEncoders;
  j["model"]["decoder"]["td_adaln"] = false;
  return j;
}

// Whether parameter `name` holds the same values in both stores.
bool same_values(const ag::ParameterStore<float>& a, const std::vector<float>& a_values, const ag::ParameterStore<float>& b,
                 const std::vector<float>& b_values, const std::string& name) {
  const auto& ea = a.entry(a.find(name));
  const auto& eb = b.entry(b.find(name));
  return ea.shape == eb.shape && std::equal(a_values.begin() + ea.offset, a_values.begin() + ea.offset + ea.shape.numel(),
                                            b_values.begin() + eb.offset);
}

train::Trainer make_trainer(const json& j, const std::string& name) {
  return train::Trainer(train::train_config_from_json(j, name), run_data({TrainData::get().scenes}), fresh_dir(name), false);
}

}  // namespace

TEST(PartialInit, InitOnlyLoadsTheEncodersAndLeavesTheDecoderFresh) {
  const auto loaded = infer::load_model_folder(pretrained_folder());
  const auto& theirs = loaded.model->params().store();
  train::Trainer t = make_trainer(cell(4), "partial_cell");
  json fresh = cell(4);
  for (const char* key : {"init", "init_only", "freeze"}) fresh.erase(key);
  train::Trainer f = make_trainer(fresh, "partial_fresh");
  const auto& mine = t.model().params().store();
  int encoder_tensors = 0, decoder_tensors = 0;
  for (const auto& e : mine.entries()) {
    if (nn::under_any(e.name, kEncoders)) {
      ++encoder_tensors;
      EXPECT_TRUE(same_values(mine, mine.values(), theirs, theirs.values(), e.name)) << e.name;
    } else {
      ++decoder_tensors;
      EXPECT_TRUE(same_values(mine, mine.values(), f.model().params().store(), f.model().params().store().values(), e.name))
          << e.name << " is not at its fresh value";
    }
  }
  EXPECT_GT(encoder_tensors, 0);
  EXPECT_GT(decoder_tensors, 0);
}

TEST(PartialInit, FrozenParametersKeepTheLoadedValuesThroughARun) {
  const auto loaded = infer::load_model_folder(pretrained_folder());
  const auto& theirs = loaded.model->params().store();
  train::Trainer frozen = make_trainer(cell(12), "partial_frozen");
  const std::vector<float> before = frozen.model().params().store().values();
  frozen.run();
  json unfrozen_json = cell(12);
  unfrozen_json.erase("freeze");
  train::Trainer unfrozen = make_trainer(unfrozen_json, "partial_unfrozen");
  unfrozen.run();
  const auto& store = frozen.model().params().store();
  int moved_decoder = 0, moved_unfrozen_encoder = 0;
  for (const auto& e : store.entries()) {
    if (nn::under_any(e.name, kEncoders)) {
      EXPECT_TRUE(same_values(store, store.values(), theirs, theirs.values(), e.name)) << e.name << " moved";
      EXPECT_TRUE(same_values(store, frozen.ema(), theirs, theirs.values(), e.name)) << e.name << "'s EMA moved";
      const auto& u = unfrozen.model().params().store();
      moved_unfrozen_encoder += !same_values(u, u.values(), theirs, theirs.values(), e.name);
    } else {
      moved_decoder += !same_values(store, store.values(), store, before, e.name);
    }
  }
  EXPECT_GT(moved_decoder, 0) << "the decoder did not train";
  EXPECT_GT(moved_unfrozen_encoder, 0) << "without 'freeze' the encoder should train";
}

TEST(PartialInit, BadKeysAndOtherEncodersAreRefusedNamingThem) {
  const auto refused = [](const json& j, const std::string& expect) {
    try {
      make_trainer(j, "partial_bad");
      ADD_FAILURE() << "accepted; expected an error naming " << expect;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    }
  };
  json typo = cell(4);
  typo["init_only"] = {"encoder.", "route_encodr."};
  refused(typo, "route_encodr.");
  json bad_freeze = cell(4);
  bad_freeze["freeze"] = {"encoders."};
  refused(bad_freeze, "freeze");
  json wider = cell(4);  // outside the decoder the configs must agree
  wider["model"]["encoder"]["lane_tokens"] = 8;
  refused(wider, "lane_tokens");
  json no_init = cell(4);
  no_init.erase("init");
  refused(no_init, "init_only");
}

}  // namespace tddm::test
