// Loader: epoch plans, a chunk cache shared by the workers, the worker threads, restore.
#include "data/loader.h"

#include <algorithm>
#include <condition_variable>
#include <list>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "data/batch.h"
#include "util/error.h"

namespace tddm::data {

namespace {

// A unit of decoding: one chunk of one file, with the kept samples it holds.
struct Unit {
  int file;
  int64_t chunk;
  std::vector<int64_t> samples;  // dataset indices
};

// Everything an epoch needs: its order and which units each batch touches.
struct Plan {
  std::vector<int64_t> order;
  std::vector<std::vector<int>> batch_units;
  std::vector<int> uses;  // per unit: batches of this epoch that touch it
};

template <class T>
void permute(std::vector<T>& v, Rng& rng) {
  for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.below(i)]);
}

}  // namespace

struct Loader::Impl {
  LoaderOptions opt;
  std::vector<std::unique_ptr<SceneDataset>> files;
  std::vector<int64_t> file_base;              // dataset index of each file's first sample
  std::vector<Unit> units;
  std::vector<std::vector<int>> unit_of_chunk;  // [file][chunk] -> unit, -1 when it keeps no sample
  std::vector<int64_t> kept;
  int64_t batches = 0;

  // Consumer position and the workers' shared state.
  LoaderState pos;
  mutable std::mutex mu;
  std::condition_variable ready_cv, work_cv;
  std::map<int64_t, SceneBatch> ready;   // by global batch number epoch * batches + b
  std::map<int64_t, std::string> failed;
  int64_t next_build = 0, consumed = 0;
  bool stop = false;
  std::vector<std::thread> workers;

  // Plans by epoch and decoded chunks by (epoch, unit).
  struct Entry {
    std::shared_ptr<const SceneChunk> chunk;
    int remaining = 0;
    bool loading = true;
    std::string error;
  };
  std::mutex plan_mu, cache_mu;
  std::condition_variable cache_cv;
  std::map<int64_t, std::shared_ptr<const Plan>> plans;
  std::map<std::pair<int64_t, int>, Entry> cache;
  // After restore() mid-epoch, the restored epoch's chunks are used only by the batches left.
  int64_t restore_epoch = -1;
  std::vector<int> restore_uses;

  // The synchronous path's own small cache.
  mutable std::mutex sync_mu;
  mutable std::list<std::pair<std::pair<int, int64_t>, std::shared_ptr<const SceneChunk>>> sync_cache;

  explicit Impl(LoaderOptions o);
  ~Impl() { stop_workers(); }

  std::pair<int, int64_t> locate(int64_t index) const {
    const int f = int(std::upper_bound(file_base.begin(), file_base.end(), index) - file_base.begin()) - 1;
    TDDM_CHECK(f >= 0 && index - file_base[f] < files[f]->size(), "loader: dataset index ", index, " out of range");
    return {f, index - file_base[f]};
  }
  int unit_of(int64_t index) const {
    auto [f, local] = locate(index);
    return unit_of_chunk[f][size_t(files[f]->chunk_of(local))];
  }

  Plan make_plan(int64_t epoch) const;
  std::shared_ptr<const Plan> plan(int64_t epoch);
  std::shared_ptr<const SceneChunk> acquire(int64_t epoch, int unit, const Plan& p, bool wait);
  void release(int64_t epoch, int unit);
  SceneBatch build(int64_t global);
  // Batch positions [first, last) of batch b of the plan's order.
  std::pair<int64_t, int64_t> part_of(int64_t b, size_t order_size) const {
    const int64_t B = opt.batch_size, end = std::min<int64_t>((b + 1) * B, int64_t(order_size));
    const int64_t last = opt.part_end < 0 ? end : std::min(end, b * B + opt.part_end);
    return {std::min(last, b * B + opt.part_begin), last};
  }
  // augment_seed: the batch's stream seed (nullptr: no augmentation); sample j draws from its own
  // stream, keyed by its position first_position + j in the whole batch.
  void assemble(const std::vector<int64_t>& idx, const std::vector<std::shared_ptr<const SceneChunk>>& chunks,
                const std::vector<int>& chunk_units, const uint64_t* augment_seed, int64_t first_position,
                SceneBatch& out) const;

  void start_workers();
  void stop_workers();
  void worker_loop();
};

Loader::Impl::Impl(LoaderOptions o) : opt(std::move(o)) {
  TDDM_CHECK(!opt.files.empty(), "loader: no data files");
  TDDM_CHECK(opt.batch_size >= 1, "loader: batch_size must be >= 1, got ", opt.batch_size);
  TDDM_CHECK(opt.workers >= 0 && opt.prefetch >= 1, "loader: workers must be >= 0 and prefetch >= 1");
  TDDM_CHECK(opt.shuffle_window >= 0, "loader: shuffle_window must be >= 0");
  TDDM_CHECK(opt.part_begin >= 0 && (opt.part_end < 0 || (opt.part_begin < opt.part_end && opt.part_end <= opt.batch_size)),
             "loader: batch part [", opt.part_begin, ", ", opt.part_end, ") is not inside a batch of ", opt.batch_size);
  const std::set<std::string> types(opt.scenario_types.begin(), opt.scenario_types.end());
  int64_t base = 0;
  for (const std::string& path : opt.files) {
    files.push_back(std::make_unique<SceneDataset>(path));
    const SceneDataset& d = *files.back();
    const int f = int(files.size()) - 1;
    file_base.push_back(base);
    unit_of_chunk.emplace_back(size_t(d.num_chunks()), -1);
    for (int64_t i = 0; i < d.size(); ++i) {
      if (!types.empty() && !types.count(d.scenario_types()[i])) continue;
      const int64_t c = d.chunk_of(i);
      if (unit_of_chunk[f][c] < 0) unit_of_chunk[f][c] = int(units.size()), units.push_back({f, c, {}});
      units[unit_of_chunk[f][c]].samples.push_back(base + i);
      kept.push_back(base + i);
    }
    base += d.size();
  }
  TDDM_CHECK(!kept.empty(), "loader: no samples", types.empty() ? "" : " of the requested scenario types", " in ",
             opt.files[0], opt.files.size() > 1 ? " and the other files" : "");
  const int64_t n = int64_t(kept.size()), B = opt.batch_size;
  batches = opt.drop_last ? n / B : (n + B - 1) / B;
  TDDM_CHECK(batches > 0, "loader: ", n, " samples make no full batch of ", B, " (drop_last)");
}

Plan Loader::Impl::make_plan(int64_t epoch) const {
  Plan p;
  p.order.reserve(kept.size());
  if (!opt.shuffle) {
    p.order = kept;
  } else {
    Rng rng = Rng::derive(opt.seed, uint64_t(epoch));
    std::vector<int> unit_order(units.size());
    for (size_t u = 0; u < units.size(); ++u) unit_order[u] = int(u);
    permute(unit_order, rng);
    const size_t window = opt.shuffle_window == 0 ? units.size() : size_t(opt.shuffle_window);
    for (size_t w = 0; w < unit_order.size(); w += window) {
      std::vector<int64_t> mixed;
      for (size_t u = w; u < std::min(unit_order.size(), w + window); ++u)
        mixed.insert(mixed.end(), units[unit_order[u]].samples.begin(), units[unit_order[u]].samples.end());
      permute(mixed, rng);
      p.order.insert(p.order.end(), mixed.begin(), mixed.end());
    }
  }
  p.batch_units.resize(size_t(batches));
  p.uses.assign(units.size(), 0);
  for (int64_t b = 0; b < batches; ++b) {
    std::vector<int>& us = p.batch_units[size_t(b)];
    const auto [first, last] = part_of(b, p.order.size());
    for (int64_t i = first; i < last; ++i) us.push_back(unit_of(p.order[i]));
    std::sort(us.begin(), us.end());
    us.erase(std::unique(us.begin(), us.end()), us.end());
    for (int u : us) ++p.uses[size_t(u)];
  }
  return p;
}

std::shared_ptr<const Plan> Loader::Impl::plan(int64_t epoch) {
  std::lock_guard<std::mutex> lock(plan_mu);
  auto it = plans.find(epoch);
  if (it != plans.end()) return it->second;
  auto p = std::make_shared<const Plan>(make_plan(epoch));
  plans[epoch] = p;
  while (plans.size() > 3) plans.erase(plans.begin());  // workers run at most one epoch ahead
  return p;
}

// The decoded chunk of a unit; the first caller decodes it. Others wait for it, or (wait = false)
// get nullptr and may decode a different chunk meanwhile.
std::shared_ptr<const SceneChunk> Loader::Impl::acquire(int64_t epoch, int unit, const Plan& p, bool wait) {
  const auto key = std::make_pair(epoch, unit);
  std::unique_lock<std::mutex> lock(cache_mu);
  auto [it, fresh] = cache.try_emplace(key);
  if (fresh) {
    it->second.remaining = epoch == restore_epoch ? restore_uses[size_t(unit)] : p.uses[size_t(unit)];
    lock.unlock();
    std::shared_ptr<const SceneChunk> chunk;
    std::string error;
    try {
      chunk = files[units[unit].file]->read_chunk(units[unit].chunk, opt.read_mode);
    } catch (const std::exception& e) {
      error = e.what();
    }
    lock.lock();
    it->second.chunk = chunk, it->second.error = error, it->second.loading = false;
    cache_cv.notify_all();
  } else {
    if (!wait && it->second.loading) return nullptr;
    const auto& entry = it->second;  // clang 14 cannot capture the structured binding itself
    cache_cv.wait(lock, [&] { return !entry.loading; });
  }
  if (!it->second.error.empty()) fail(it->second.error);
  return it->second.chunk;
}

void Loader::Impl::release(int64_t epoch, int unit) {
  std::lock_guard<std::mutex> lock(cache_mu);
  auto it = cache.find({epoch, unit});
  if (it != cache.end() && --it->second.remaining <= 0) cache.erase(it);
}

void Loader::Impl::assemble(const std::vector<int64_t>& idx, const std::vector<std::shared_ptr<const SceneChunk>>& chunks,
                            const std::vector<int>& chunk_units, const uint64_t* augment_seed,
                            int64_t first_position, SceneBatch& out) const {
  out = empty_batch(int(idx.size()));
  for (size_t j = 0; j < idx.size(); ++j) {
    auto [f, local] = locate(idx[j]);
    const int u = unit_of(idx[j]);
    const size_t c = size_t(std::find(chunk_units.begin(), chunk_units.end(), u) - chunk_units.begin());
    SceneSample s = files[f]->sample_from(*chunks[c], local);
    bool augmented = false;
    if (augment_seed) {
      Rng rng = Rng::derive(*augment_seed, uint64_t(first_position) + j);
      retime_speed(s, opt.augment, rng);  // first: the perturbation starts from the new speed
      augmented = perturb_state(s, opt.augment, rng);
      drop_speed_limits(s, opt.augment, rng);
      drop_ego_state(s, opt.augment, rng);  // after the perturbation, which reads vx
    }
    put_sample(out, int(j), s, opt.stats, idx[j], augmented, opt.input_rules);
  }
}

SceneBatch Loader::Impl::build(int64_t global) {
  const int64_t epoch = global / batches, b = global % batches;
  const auto p = plan(epoch);
  const auto [first, last] = part_of(b, p->order.size());
  const std::vector<int64_t> idx(p->order.begin() + first, p->order.begin() + last);
  const std::vector<int>& us = p->batch_units[size_t(b)];
  std::vector<std::shared_ptr<const SceneChunk>> chunks(us.size());
  struct Release {  // hand the chunks back even when assembly throws
    Impl* impl;
    int64_t epoch;
    const std::vector<int>& us;
    const std::vector<std::shared_ptr<const SceneChunk>>& chunks;
    ~Release() {
      for (size_t i = 0; i < us.size(); ++i)
        if (chunks[i]) impl->release(epoch, us[i]);
    }
  } release{this, epoch, us, chunks};
  // Workers building neighbouring batches need the same chunks: rather than queue behind a chunk
  // another worker is decoding, decode the next free one, and wait only when none is left.
  for (size_t left = us.size(); left > 0;) {
    bool progressed = false;
    for (size_t i = 0; i < us.size(); ++i)
      if (!chunks[i] && (chunks[i] = acquire(epoch, us[i], *p, false))) --left, progressed = true;
    for (size_t i = 0; !progressed && i < us.size(); ++i)
      if (!chunks[i]) chunks[i] = acquire(epoch, us[i], *p, true), --left, progressed = true;
  }
  const uint64_t batch_seed = Rng::derive(opt.augment_seed, (uint64_t(epoch) << 32) ^ uint64_t(b)).next_u64();
  SceneBatch out;
  assemble(idx, chunks, us, uses_rng(opt.augment) ? &batch_seed : nullptr, first - b * opt.batch_size, out);
  return out;
}

void Loader::Impl::worker_loop() {
  for (;;) {
    int64_t g;
    {
      std::unique_lock<std::mutex> lock(mu);
      work_cv.wait(lock, [&] { return stop || next_build < consumed + opt.prefetch; });
      if (stop) return;
      g = next_build++;
    }
    SceneBatch batch;
    std::string error;
    try {
      batch = build(g);
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::lock_guard<std::mutex> lock(mu);
    if (error.empty()) ready[g] = std::move(batch);
    else failed[g] = error;
    ready_cv.notify_all();
  }
}

void Loader::Impl::start_workers() {
  if (!workers.empty() || opt.workers == 0) return;
  stop = false;
  for (int i = 0; i < opt.workers; ++i) workers.emplace_back([this] { worker_loop(); });
}

void Loader::Impl::stop_workers() {
  {
    std::lock_guard<std::mutex> lock(mu);
    stop = true;
  }
  work_cv.notify_all();
  for (auto& t : workers) t.join();
  workers.clear();
  ready.clear();
  failed.clear();
  std::lock_guard<std::mutex> lock(cache_mu);
  cache.clear();
}

// ---- the public face ----

Loader::Loader(LoaderOptions opt) : impl_(std::make_unique<Impl>(std::move(opt))) {}
Loader::~Loader() = default;

int64_t Loader::num_samples() const { return int64_t(impl_->kept.size()); }
int64_t Loader::batches_per_epoch() const { return impl_->batches; }
const LoaderOptions& Loader::options() const { return impl_->opt; }
const std::vector<int64_t>& Loader::indices() const { return impl_->kept; }
LoaderState Loader::state() const { return impl_->pos; }

std::vector<int64_t> Loader::epoch_order(int64_t epoch) const { return impl_->make_plan(epoch).order; }

bool Loader::next(SceneBatch& out) {
  Impl& m = *impl_;
  if (m.pos.position == m.batches) {
    ++m.pos.epoch, m.pos.position = 0;
    return false;
  }
  const int64_t g = m.pos.epoch * m.batches + m.pos.position;
  if (m.opt.workers == 0) {
    out = m.build(g);
  } else {
    m.start_workers();
    std::unique_lock<std::mutex> lock(m.mu);
    m.ready_cv.wait(lock, [&] { return m.ready.count(g) || m.failed.count(g); });
    if (m.failed.count(g)) fail(m.failed[g]);
    out = std::move(m.ready[g]);
    m.ready.erase(g);
    m.consumed = g + 1;
    m.work_cv.notify_all();
  }
  ++m.pos.position;
  return true;
}

void Loader::restore(const LoaderState& s) {
  Impl& m = *impl_;
  TDDM_CHECK(s.epoch >= 0 && s.position >= 0 && s.position <= m.batches, "loader: cannot restore to epoch ", s.epoch,
             " position ", s.position, " (", m.batches, " batches per epoch)");
  m.stop_workers();
  m.pos = s;
  m.next_build = m.consumed = s.epoch * m.batches + s.position;
  const auto p = m.plan(s.epoch);
  m.restore_epoch = s.epoch;
  m.restore_uses.assign(m.units.size(), 0);
  for (int64_t b = s.position; b < m.batches; ++b)
    for (int u : p->batch_units[size_t(b)]) ++m.restore_uses[size_t(u)];
}

SceneDataset::Timing Loader::decode_timing() const {
  SceneDataset::Timing t;
  for (const auto& f : impl_->files) {
    const SceneDataset::Timing ft = f->timing();
    t.total_s += ft.total_s, t.in_hdf5_s += ft.in_hdf5_s, t.samples += ft.samples;
  }
  return t;
}

SceneBatch Loader::get(const std::vector<int64_t>& indices) const {
  const Impl& m = *impl_;
  TDDM_CHECK(!indices.empty(), "loader: get() needs at least one index");
  std::vector<std::shared_ptr<const SceneChunk>> chunks;
  std::vector<std::pair<int, int64_t>> seen;  // (file, chunk) of chunks[i]
  for (int64_t i : indices) {
    auto [f, local] = m.locate(i);
    const std::pair<int, int64_t> fc{f, m.files[f]->chunk_of(local)};
    if (std::find(seen.begin(), seen.end(), fc) != seen.end()) continue;
    seen.push_back(fc);
    std::shared_ptr<const SceneChunk> chunk;
    {
      std::lock_guard<std::mutex> lock(m.sync_mu);
      for (auto it = m.sync_cache.begin(); it != m.sync_cache.end(); ++it)
        if (it->first == fc) {
          chunk = it->second;
          m.sync_cache.splice(m.sync_cache.begin(), m.sync_cache, it);
          break;
        }
    }
    if (!chunk) {
      chunk = m.files[f]->read_chunk(fc.second, m.opt.read_mode);
      std::lock_guard<std::mutex> lock(m.sync_mu);
      m.sync_cache.emplace_front(fc, chunk);
      if (m.sync_cache.size() > 8) m.sync_cache.pop_back();
    }
    chunks.push_back(chunk);
  }
  // assemble() finds a sample's chunk by unit id; here samples may lie outside the filter, so
  // match by (file, chunk) instead.
  SceneBatch out = empty_batch(int(indices.size()));
  for (size_t j = 0; j < indices.size(); ++j) {
    auto [f, local] = m.locate(indices[j]);
    const std::pair<int, int64_t> fc{f, m.files[f]->chunk_of(local)};
    const size_t c = size_t(std::find(seen.begin(), seen.end(), fc) - seen.begin());
    SceneSample s = m.files[f]->sample_from(*chunks[c], local);
    put_sample(out, int(j), s, m.opt.stats, indices[j], false, m.opt.input_rules);
  }
  return out;
}

}  // namespace tddm::data
