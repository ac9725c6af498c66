#include "train/checkpoint.h"

#include <cmath>

#include "util/error.h"
#include "util/files.h"
#include "util/h5.h"

namespace tddm::train {

void save_checkpoint(const std::string& path, const nn::TddmModel& model, const std::vector<float>& ema, AdamW& adam,
                     const TrainState& state, const json& config) {
  const auto& store = model.params().store();
  const hsize_t n = hsize_t(store.numel());
  AtomicPath out(path);
  {
    h5::File f = h5::File::create(out.temp());
    const h5::Location root = f.root();
    h5::set_attr(root, "format", std::string("tddm.checkpoint"));
    h5::set_attr(root, "config", config.dump());
    h5::set_attr(root, "step", state.step);
    h5::set_attr(root, "samples", state.samples);
    h5::set_attr(root, "skipped", state.skipped);
    h5::set_attr(root, "elapsed_s", state.elapsed_s);
    h5::set_attr(root, "loader_epoch", state.loader.epoch);
    h5::set_attr(root, "loader_position", state.loader.position);
    h5::set_attr(root, "adam_steps", adam.steps());
    h5::set_attr(root, "running_count", state.running.count);
    const std::vector<double> sums = state.running.sums();
    h5::write(root, "running", sums, {hsize_t(sums.size())});
    h5::write(root, "params", store.values(), {n});
    h5::write(root, "ema", ema, {n});
    h5::write(root, "adam_m", adam.m(), {n});
    h5::write(root, "adam_v", adam.v(), {n});
    std::vector<std::string> names;
    std::vector<int64_t> sizes;
    for (const auto& e : store.entries()) names.push_back(e.name), sizes.push_back(e.shape.numel());
    h5::write_strings(root, "param_names", names);
    h5::write(root, "param_sizes", sizes, {hsize_t(sizes.size())});
  }
  out.commit();
}

void load_checkpoint(const std::string& path, nn::TddmModel& model, std::vector<float>& ema, AdamW& adam, TrainState& state) {
  h5::File f = h5::File::open_read(path);
  const h5::Location root = f.root();
  TDDM_CHECK(h5::has_attr(root, "format") && h5::attr_string(root, "format") == "tddm.checkpoint", path,
             ": not a tddm checkpoint");
  auto& store = model.params().store();
  // Every shape is checked before its dataset is read: a damaged header's count must not allocate.
  const hsize_t count = hsize_t(store.count()), numel = hsize_t(store.numel());
  h5::expect_shape(root, "param_names", {count});
  h5::expect_shape(root, "param_sizes", {count});
  const auto names = h5::read_strings(root, "param_names");
  const auto sizes = h5::read<int64_t>(root, "param_sizes");
  for (int i = 0; i < store.count(); ++i) {
    const auto& e = store.entry(i);
    TDDM_CHECK(names[i] == e.name && sizes[i] == e.shape.numel(), path, ": parameter ", i, " is '", names[i], "' (",
               sizes[i], " values), the model expects '", e.name, "' (", e.shape.numel(), ")");
  }
  auto read_flat = [&](const char* key, std::vector<float>& dst) {
    h5::expect_shape(root, key, {numel});
    dst = h5::read<float>(root, key);
    // Training never writes a non-finite value (a non-finite step is skipped), so one here is corruption.
    for (int i = 0; i < store.count(); ++i) {
      const auto& e = store.entry(i);
      for (int64_t j = 0; j < e.shape.numel(); ++j)
        TDDM_CHECK(std::isfinite(dst[size_t(e.offset + j)]), path, ": dataset '", key, "' holds ", dst[size_t(e.offset + j)],
                   " in parameter '", e.name, "' (element ", j, "): the checkpoint is corrupt");
    }
  };
  read_flat("params", store.values());
  read_flat("ema", ema);
  read_flat("adam_m", adam.m());
  read_flat("adam_v", adam.v());
  adam.set_steps(h5::attr_int(root, "adam_steps"));
  state.step = h5::attr_int(root, "step");
  state.samples = h5::attr_int(root, "samples");
  state.skipped = h5::attr_int(root, "skipped");
  state.elapsed_s = h5::attr_double(root, "elapsed_s");
  state.loader.epoch = h5::attr_int(root, "loader_epoch");
  state.loader.position = h5::attr_int(root, "loader_position");
  h5::expect_shape(root, "running", {6});
  const std::vector<double> sums = h5::read<double>(root, "running");
  state.running.set_sums(sums);
  state.running.count = h5::attr_int(root, "running_count");
  TDDM_CHECK(state.step >= 0 && state.samples >= 0 && state.skipped >= 0 && adam.steps() >= 0 && state.running.count >= 0 &&
                 state.loader.epoch >= 0 && state.loader.position >= 0 && std::isfinite(state.elapsed_s),
             path, ": negative or non-finite counters (step ", state.step, ", samples ", state.samples, ", adam_steps ",
             adam.steps(), "): the checkpoint is corrupt");
}

json checkpoint_config(const std::string& path) {
  h5::File f = h5::File::open_read(path);
  try {
    return json::parse(h5::attr_string(f.root(), "config"));
  } catch (const json::exception& e) {  // parse errors, and numbers beyond double (out_of_range)
    fail(path, ": corrupt config in checkpoint: ", e.what());
  }
}

}  // namespace tddm::train
