// ScenarioWriter: streams scenarios into the pooled layout of data/scenario_layout.h.
#include <array>
#include <optional>
#include <unordered_set>

#include "data/chunk_pipeline.h"
#include "data/h5_table.h"
#include "data/scenario_io.h"
#include "data/scenario_layout.h"
#include "util/error.h"
#include "util/files.h"
#include "util/h5.h"

namespace tddm::data {

namespace {

hid_t h5_type(layout::Dtype d) {
  switch (d) {
    case layout::Dtype::F64: return H5T_NATIVE_DOUBLE;
    case layout::Dtype::F32: return H5T_NATIVE_FLOAT;
    case layout::Dtype::I64: return H5T_NATIVE_INT64;
    case layout::Dtype::U64: return H5T_NATIVE_UINT64;
    case layout::Dtype::U8: return H5T_NATIVE_UINT8;
  }
  return -1;
}
size_t dtype_size(layout::Dtype d) {
  switch (d) {
    case layout::Dtype::F64: case layout::Dtype::I64: case layout::Dtype::U64: return 8;
    case layout::Dtype::F32: return 4;
    case layout::Dtype::U8: return 1;
  }
  return 0;
}

// One scenario's rows for every column of every pool, gathered before appending.
struct Rows {
  std::vector<int64_t> lane_ids, lane_counts, links, crosswalk_ids, crosswalk_counts, stop_ids, stop_counts,
      area_counts, route, light_ids, track_ids, track_spans;
  std::vector<double> speed_limits, points, ego;
  std::vector<uint8_t> lane_flags, light_states, track_types, track_valid;
  std::vector<double> track_xy;
  std::vector<float> track_state;
};

void add_points(std::vector<double>& out, const std::vector<Vec2>& pts) {
  for (auto p : pts) out.push_back(p.x), out.push_back(p.y);
}

void gather_map(const Map& m, Rows& r) {
  for (const Lane& l : m.lanes) {
    r.lane_ids.insert(r.lane_ids.end(), {l.id, l.roadblock_id, l.left_neighbor, l.right_neighbor, l.traffic_light_id});
    r.speed_limits.push_back(l.speed_limit);
    r.lane_flags.insert(r.lane_flags.end(), {uint8_t(l.is_connector), uint8_t(l.is_pickup_dropoff)});
    r.lane_counts.insert(r.lane_counts.end(), {int64_t(l.centerline.size()), int64_t(l.left_boundary.size()),
                                               int64_t(l.right_boundary.size()), int64_t(l.successors.size()),
                                               int64_t(l.predecessors.size())});
    add_points(r.points, l.centerline);
    add_points(r.points, l.left_boundary);
    add_points(r.points, l.right_boundary);
    r.links.insert(r.links.end(), l.successors.begin(), l.successors.end());
    r.links.insert(r.links.end(), l.predecessors.begin(), l.predecessors.end());
  }
  for (const Crosswalk& c : m.crosswalks) {
    r.crosswalk_ids.push_back(c.id);
    r.crosswalk_counts.push_back(int64_t(c.polygon.size()));
    add_points(r.points, c.polygon);
  }
  for (const StopLine& sl : m.stop_lines) {
    r.stop_ids.insert(r.stop_ids.end(), {sl.id, sl.lane_id, sl.traffic_light_id});
    r.stop_counts.push_back(int64_t(sl.polygon.size()));
    add_points(r.points, sl.polygon);
  }
  for (const Polygon& a : m.drivable_areas) {
    r.area_counts.push_back(int64_t(a.size()));
    add_points(r.points, a);
  }
}

// Tracks store only the frames from their first to their last valid one.
void gather_tracks(const Scenario& s, Rows& r) {
  for (const Track& t : s.tracks) {
    int64_t first = -1, last = -1;
    for (size_t f = 0; f < t.states.size(); ++f)
      if (t.states[f].valid) {
        if (first < 0) first = int64_t(f);
        last = int64_t(f);
      }
    const int64_t count = first < 0 ? 0 : last - first + 1;
    r.track_ids.push_back(t.id);
    r.track_types.push_back(uint8_t(t.type));
    r.track_spans.insert(r.track_spans.end(), {std::max<int64_t>(first, 0), count});
    for (int64_t f = first; f >= 0 && f <= last; ++f) {
      const AgentState& a = t.states[f];
      r.track_xy.insert(r.track_xy.end(), {a.x, a.y});
      r.track_state.insert(r.track_state.end(),
                           {float(a.heading), float(a.vx), float(a.vy), float(a.length), float(a.width)});
      r.track_valid.push_back(uint8_t(a.valid));
    }
  }
}

void gather(const Scenario& s, Rows& r) {
  gather_map(s.map, r);
  r.route = s.route_roadblocks;
  r.light_ids = s.lights.light_ids;
  for (LightState st : s.lights.states) r.light_states.push_back(uint8_t(st));
  gather_tracks(s, r);
  for (const EgoState& e : s.ego)
    r.ego.insert(r.ego.end(), {e.x, e.y, e.heading, e.vx, e.vy, e.ax, e.ay, e.steering, e.yaw_rate});
}

constexpr int kDeflateLevel = 1;  // fastest zlib level: the writer must keep up with the generator

}  // namespace

struct ScenarioWriter::Impl {
  AtomicPath out;
  std::optional<h5::File> file;
  ChunkPipeline pipeline;  // before the tables: they hand it chunks until they close
  std::vector<h5::Group> groups;
  std::array<std::vector<h5t::AppendTable>, layout::kNumPools> tables;
  std::array<std::vector<int64_t>, layout::kNumPools> index;  // begin, end per scenario
  std::vector<std::string> ids, types, map_names;
  std::vector<int64_t> frames;
  std::vector<double> dts, geometry;
  std::vector<uint64_t> seeds;
  std::unordered_set<std::string> seen;
  std::string world_version;
  bool closed = false;

  Impl(const std::string& path, int threads)
      : out(path), file(h5::File::create(out.temp())), pipeline(threads, kDeflateLevel) {
    for (int p = 0; p < layout::kNumPools; ++p) {
      const layout::PoolSpec& spec = layout::pools()[p];
      groups.push_back(h5::Group::create(file->root(), spec.name));
      for (const layout::Column& c : spec.columns)
        tables[p].emplace_back(groups.back().loc(), c.name, h5_type(c.dtype), dtype_size(c.dtype), c.row_shape,
                               h5t::TableOptions{spec.chunk_rows, c.compressed ? kDeflateLevel : 0, &pipeline});
    }
  }

  // Appends one column's rows, recording the pool's range on the first column.
  template <class T>
  void put(int pool, int column, const std::vector<T>& values) {
    h5t::AppendTable& t = tables[pool][column];
    if (column == 0) index[pool].push_back(int64_t(t.rows()));
    t.append(values);
    if (column == 0) index[pool].push_back(int64_t(t.rows()));
  }
};

ScenarioWriter::ScenarioWriter(const std::string& path, int threads) : impl_(std::make_unique<Impl>(path, threads)) {}
ScenarioWriter::~ScenarioWriter() = default;

int64_t ScenarioWriter::count() const { return int64_t(impl_->ids.size()); }

void ScenarioWriter::set_world_version(const std::string& version) { impl_->world_version = version; }

void ScenarioWriter::add(const Scenario& s) {
  Impl& w = *impl_;
  TDDM_CHECK(!w.closed, w.out.final_path(), ": writer already closed");
  validate(s);
  TDDM_CHECK(!s.id.empty(), w.out.final_path(), ": scenario #", w.ids.size(), " has an empty id");
  TDDM_CHECK(w.seen.insert(s.id).second, w.out.final_path(), ": duplicate scenario id '", s.id, "'");
  Rows r;
  gather(s, r);
  using namespace layout;
  w.put(kLanes, 0, r.lane_ids), w.put(kLanes, 1, r.speed_limits), w.put(kLanes, 2, r.lane_flags),
      w.put(kLanes, 3, r.lane_counts);
  w.put(kPoints, 0, r.points);
  w.put(kLaneLinks, 0, r.links);
  w.put(kCrosswalks, 0, r.crosswalk_ids), w.put(kCrosswalks, 1, r.crosswalk_counts);
  w.put(kStopLines, 0, r.stop_ids), w.put(kStopLines, 1, r.stop_counts);
  w.put(kDrivableAreas, 0, r.area_counts);
  w.put(kRoute, 0, r.route);
  w.put(kLights, 0, r.light_ids);
  w.put(kLightStates, 0, r.light_states);
  w.put(kTracks, 0, r.track_ids), w.put(kTracks, 1, r.track_types), w.put(kTracks, 2, r.track_spans);
  w.put(kTrackStates, 0, r.track_xy), w.put(kTrackStates, 1, r.track_state), w.put(kTrackStates, 2, r.track_valid);
  w.put(kEgo, 0, r.ego);
  w.ids.push_back(s.id);
  w.types.push_back(s.type);
  w.map_names.push_back(s.map.name);
  w.frames.insert(w.frames.end(), {s.num_frames, s.sim_start_frame, s.sim_num_steps});
  w.dts.push_back(s.dt);
  w.seeds.push_back(s.seed);
  const VehicleGeometry& g = s.ego_geometry;
  w.geometry.insert(w.geometry.end(),
                    {g.length, g.width, g.rear_axle_to_center, g.rear_axle_to_front, g.rear_axle_to_rear, g.wheelbase});
}

void ScenarioWriter::close() {
  Impl& w = *impl_;
  if (w.closed) return;
  const hsize_t n = w.ids.size();
  const h5::WriteOptions opt{1024, 1, true};
  h5::Location root = w.file->root();
  h5::Group sc = h5::Group::create(root, "scenarios");
  h5::write_strings(sc.loc(), "id", w.ids);
  h5::write_strings(sc.loc(), "type", w.types);
  h5::write_strings(sc.loc(), "map_name", w.map_names);
  h5::write(sc.loc(), "frames", w.frames, {n, 3}, opt);
  h5::write(sc.loc(), "dt", w.dts, {n}, opt);
  h5::write(sc.loc(), "seed", w.seeds, {n}, opt);
  h5::write(sc.loc(), "ego_geometry", w.geometry, {n, 6}, opt);
  h5::Group ix = h5::Group::create(root, "index");
  for (int p = 0; p < layout::kNumPools; ++p) {
    for (auto& t : w.tables[p]) t.close();
    h5::write(ix.loc(), layout::pools()[p].name, w.index[p], {n, 2}, opt);
  }
  h5::set_attr(root, "format", std::string(kScenarioFormat));
  h5::set_attr(root, "schema_version", kScenarioSchemaVersion);
  h5::set_attr(root, "num_scenarios", int64_t(n));
  if (!w.world_version.empty()) h5::set_attr(root, "world_version", w.world_version);
  w.groups.clear();
  { h5::Group done_sc = std::move(sc), done_ix = std::move(ix); }  // close before the file
  w.file.reset();
  w.out.commit();
  w.closed = true;
}

void write_scenarios(const std::string& path, const std::vector<Scenario>& scenarios) {
  ScenarioWriter w(path);
  for (const Scenario& s : scenarios) w.add(s);
  w.close();
}

}  // namespace tddm::data
