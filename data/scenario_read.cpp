// ScenarioFile: validates a scenario file's structure on open, then reads single scenarios.
#include <array>
#include <cmath>

#include "data/h5_table.h"
#include "data/scenario_io.h"
#include "data/scenario_layout.h"
#include "util/error.h"
#include "util/h5.h"

namespace tddm::data {

namespace {

h5t::Table open_column(const h5::Location& loc, const layout::Column& c) {
  using layout::Dtype;
  switch (c.dtype) {
    case Dtype::F64: return h5t::Table::open<double>(loc, c.name, c.row_shape);
    case Dtype::F32: return h5t::Table::open<float>(loc, c.name, c.row_shape);
    case Dtype::I64: return h5t::Table::open<int64_t>(loc, c.name, c.row_shape);
    case Dtype::U64: return h5t::Table::open<uint64_t>(loc, c.name, c.row_shape);
    case Dtype::U8: return h5t::Table::open<uint8_t>(loc, c.name, c.row_shape);
  }
  fail("unknown dtype");
}

// Raw rows of one scenario, read under the file's lock and parsed after it.
struct RawScenario {
  std::array<std::vector<std::vector<unsigned char>>, layout::kNumPools> cols;
  std::array<int64_t, layout::kNumPools> rows{};
  std::vector<int64_t> frames;
  double dt = 0;
  uint64_t seed = 0;
  std::vector<double> geometry;
  template <class T>
  const T* col(int pool, int c) const { return reinterpret_cast<const T*>(cols[pool][c].data()); }
};

// Reads the next `n` elements of a count-driven stream (points, links), checking that it has them.
class Cursor {
 public:
  Cursor(const double* xy, int64_t n, std::string where) : xy_(xy), n_(n), where_(std::move(where)) {}
  std::vector<Vec2> take(int64_t count, const char* what) {
    TDDM_CHECK(count >= 0 && pos_ + count <= n_, where_, ": key 'points': ", what, " needs ", count,
               " points past row ", pos_, " of ", n_);
    std::vector<Vec2> out(static_cast<size_t>(count));
    for (int64_t i = 0; i < count; ++i) {
      out[i] = {xy_[2 * (pos_ + i)], xy_[2 * (pos_ + i) + 1]};
      TDDM_CHECK(std::isfinite(out[i].x) && std::isfinite(out[i].y), where_, ": key 'points': ", what,
                 " has a non-finite point");
    }
    pos_ += count;
    return out;
  }
  int64_t remaining() const { return n_ - pos_; }

 private:
  const double* xy_;
  int64_t n_, pos_ = 0;
  std::string where_;
};

void parse_map(const RawScenario& raw, Scenario& s, const std::string& where) {
  using namespace layout;
  Cursor points(raw.col<double>(kPoints, 0), raw.rows[kPoints], where);
  const int64_t* links = raw.col<int64_t>(kLaneLinks, 0);
  int64_t link_pos = 0;
  const int64_t* ids = raw.col<int64_t>(kLanes, 0);
  const double* limits = raw.col<double>(kLanes, 1);
  const uint8_t* flags = raw.col<uint8_t>(kLanes, 2);
  const int64_t* counts = raw.col<int64_t>(kLanes, 3);
  s.map.lanes.resize(size_t(raw.rows[kLanes]));
  for (int64_t i = 0; i < raw.rows[kLanes]; ++i) {
    Lane& l = s.map.lanes[i];
    const int64_t* id = ids + 5 * i;
    l.id = id[0], l.roadblock_id = id[1], l.left_neighbor = id[2], l.right_neighbor = id[3], l.traffic_light_id = id[4];
    l.speed_limit = limits[i];
    TDDM_CHECK(std::isfinite(l.speed_limit) && l.speed_limit >= 0, where, ": key 'lanes/speed_limit': lane ", l.id,
               " has ", l.speed_limit);
    l.is_connector = flags[2 * i] != 0, l.is_pickup_dropoff = flags[2 * i + 1] != 0;
    const int64_t* c = counts + 5 * i;
    l.centerline = points.take(c[0], "a lane centreline");
    l.left_boundary = points.take(c[1], "a lane boundary");
    l.right_boundary = points.take(c[2], "a lane boundary");
    TDDM_CHECK(c[3] >= 0 && c[4] >= 0 && link_pos + c[3] + c[4] <= raw.rows[kLaneLinks], where,
               ": key 'lanes/counts': lane ", l.id, " names more links than 'lane_links' holds");
    l.successors.assign(links + link_pos, links + link_pos + c[3]);
    link_pos += c[3];
    l.predecessors.assign(links + link_pos, links + link_pos + c[4]);
    link_pos += c[4];
  }
  TDDM_CHECK(link_pos == raw.rows[kLaneLinks], where, ": key 'lane_links': ", raw.rows[kLaneLinks] - link_pos,
             " rows not claimed by any lane");
  for (int64_t i = 0; i < raw.rows[kCrosswalks]; ++i)
    s.map.crosswalks.push_back({raw.col<int64_t>(kCrosswalks, 0)[i],
                                points.take(raw.col<int64_t>(kCrosswalks, 1)[i], "a crosswalk")});
  for (int64_t i = 0; i < raw.rows[kStopLines]; ++i) {
    const int64_t* id = raw.col<int64_t>(kStopLines, 0) + 3 * i;
    StopLine sl;
    sl.id = id[0], sl.lane_id = id[1], sl.traffic_light_id = id[2];
    sl.polygon = points.take(raw.col<int64_t>(kStopLines, 1)[i], "a stop line");
    s.map.stop_lines.push_back(std::move(sl));
  }
  for (int64_t i = 0; i < raw.rows[kDrivableAreas]; ++i)
    s.map.drivable_areas.push_back(points.take(raw.col<int64_t>(kDrivableAreas, 0)[i], "a drivable area"));
  TDDM_CHECK(points.remaining() == 0, where, ": key 'points': ", points.remaining(), " rows not claimed by any polyline");
}

void parse_lights(const RawScenario& raw, Scenario& s, const std::string& where) {
  using namespace layout;
  const int64_t* ids = raw.col<int64_t>(kLights, 0);
  s.lights.light_ids.assign(ids, ids + raw.rows[kLights]);
  TDDM_CHECK(raw.rows[kLightStates] == raw.rows[kLights] * s.num_frames, where, ": key 'light_states': ",
             raw.rows[kLightStates], " rows, expected ", raw.rows[kLights], " lights x ", s.num_frames, " frames");
  const uint8_t* st = raw.col<uint8_t>(kLightStates, 0);
  s.lights.states.resize(size_t(raw.rows[kLightStates]));
  for (int64_t i = 0; i < raw.rows[kLightStates]; ++i) {
    TDDM_CHECK(st[i] <= uint8_t(LightState::Unknown), where, ": key 'light_states/state': value ", int(st[i]),
               " is not a light state (0-3)");
    s.lights.states[i] = LightState(st[i]);
  }
}

void parse_tracks(const RawScenario& raw, Scenario& s, const std::string& where) {
  using namespace layout;
  const int64_t* spans = raw.col<int64_t>(kTracks, 2);
  const uint8_t* types = raw.col<uint8_t>(kTracks, 1);
  const double* xy = raw.col<double>(kTrackStates, 0);
  const float* st = raw.col<float>(kTrackStates, 1);
  const uint8_t* valid = raw.col<uint8_t>(kTrackStates, 2);
  int64_t row = 0;
  s.tracks.resize(size_t(raw.rows[kTracks]));
  for (int64_t i = 0; i < raw.rows[kTracks]; ++i) {
    Track& t = s.tracks[i];
    t.id = raw.col<int64_t>(kTracks, 0)[i];
    TDDM_CHECK(types[i] <= uint8_t(AgentType::GenericObject), where, ": key 'tracks/type': track ", t.id,
               " has type ", int(types[i]));
    t.type = AgentType(types[i]);
    const int64_t first = spans[2 * i], count = spans[2 * i + 1];
    TDDM_CHECK(first >= 0 && count >= 0 && first + count <= s.num_frames, where, ": key 'tracks/span': track ",
               t.id, " spans frames [", first, ", ", first + count, ") of ", s.num_frames);
    TDDM_CHECK(row + count <= raw.rows[kTrackStates], where, ": key 'track_states': track ", t.id,
               " needs rows past the scenario's ", raw.rows[kTrackStates]);
    t.states.assign(size_t(s.num_frames), AgentState{});
    for (int64_t k = 0; k < count; ++k, ++row) {
      AgentState& a = t.states[first + k];
      a.x = xy[2 * row], a.y = xy[2 * row + 1];
      const float* v = st + 5 * row;
      a.heading = v[0], a.vx = v[1], a.vy = v[2], a.length = v[3], a.width = v[4];
      a.valid = valid[row] != 0;
    }
  }
  TDDM_CHECK(row == raw.rows[kTrackStates], where, ": key 'track_states': ", raw.rows[kTrackStates] - row,
             " rows not claimed by any track");
}

void parse_ego(const RawScenario& raw, Scenario& s, const std::string& where) {
  using namespace layout;
  TDDM_CHECK(raw.rows[kEgo] == s.num_frames, where, ": key 'ego/state': ", raw.rows[kEgo], " rows, expected ",
             s.num_frames, " frames");
  const double* e = raw.col<double>(kEgo, 0);
  s.ego.resize(size_t(s.num_frames));
  for (int64_t f = 0; f < s.num_frames; ++f) {
    const double* v = e + 9 * f;
    s.ego[f] = {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]};
  }
  const double* g = raw.geometry.data();
  s.ego_geometry = {g[0], g[1], g[2], g[3], g[4], g[5]};
  for (int k = 0; k < 6; ++k)
    TDDM_CHECK(std::isfinite(g[k]) && g[k] >= 0, where, ": key 'scenarios/ego_geometry': value ", g[k]);
}

}  // namespace

struct ScenarioFile::Tables {
  h5::File file;
  std::array<std::vector<h5t::Table>, layout::kNumPools> cols;
  std::vector<int64_t> index[layout::kNumPools];  // [S, 2] per pool
  std::vector<int64_t> frames;
  std::vector<double> dt, geometry;
  std::vector<uint64_t> seed;
};

ScenarioFile::ScenarioFile(const std::string& path) : path_(path) {
  h5::File file = h5::File::open_read(path);
  const h5::Location root = file.root();
  TDDM_CHECK(h5::has_attr(root, "format") && h5::attr_string(root, "format") == kScenarioFormat, path,
             ": not a scenario file (attribute 'format' is not '", kScenarioFormat, "')");
  TDDM_CHECK(h5::has_attr(root, "schema_version"), path, ": attribute 'schema_version' missing");
  const int64_t version = h5::attr_int(root, "schema_version");
  TDDM_CHECK(version == kScenarioSchemaVersion, path, ": schema_version ", version, ", this build reads ",
             kScenarioSchemaVersion);
  if (h5::has_attr(root, "world_version")) world_version_ = h5::attr_string(root, "world_version");
  TDDM_CHECK(h5::exists(root, "scenarios"), path, ": group 'scenarios' missing");
  TDDM_CHECK(h5::exists(root, "index"), path, ": group 'index' missing");
  const h5::Group sc = h5::Group::open(root, "scenarios");
  ids_ = h5::read_strings(sc.loc(), "id");
  types_ = h5::read_strings(sc.loc(), "type");
  map_names_ = h5::read_strings(sc.loc(), "map_name");
  const size_t n = ids_.size();
  TDDM_CHECK(types_.size() == n && map_names_.size() == n, path, ": 'scenarios/type' and 'scenarios/map_name' must have ",
             n, " rows like 'scenarios/id'");
  auto tables = std::make_unique<Tables>(Tables{std::move(file), {}, {}, {}, {}, {}, {}});
  auto read_scenario_column = [&](const layout::Column& c, auto& out) {
    h5t::Table t = open_column(sc.loc(), c);
    TDDM_CHECK(t.rows() == n, t.where(), ": ", t.rows(), " rows, expected ", n, " scenarios");
    out = t.template read<typename std::decay_t<decltype(out)>::value_type>(0, n);
  };
  const auto& sc_cols = layout::scenario_columns();
  read_scenario_column(sc_cols[0], tables->frames);
  read_scenario_column(sc_cols[1], tables->dt);
  read_scenario_column(sc_cols[2], tables->seed);
  read_scenario_column(sc_cols[3], tables->geometry);
  const h5::Group ix = h5::Group::open(root, "index");
  for (int p = 0; p < layout::kNumPools; ++p) {
    const layout::PoolSpec& spec = layout::pools()[p];
    TDDM_CHECK(h5::exists(root, spec.name), path, ": group '", spec.name, "' missing");
    const h5::Group g = h5::Group::open(root, spec.name);
    for (const layout::Column& c : spec.columns) tables->cols[p].push_back(open_column(g.loc(), c));
    const hsize_t pool_rows = tables->cols[p][0].rows();
    for (const h5t::Table& t : tables->cols[p])
      TDDM_CHECK(t.rows() == pool_rows, t.where(), ": ", t.rows(), " rows, but '", spec.name, "/",
                 spec.columns[0].name, "' has ", pool_rows);
    h5t::Table index = h5t::Table::open<int64_t>(ix.loc(), spec.name, {2});
    TDDM_CHECK(index.rows() == n, index.where(), ": ", index.rows(), " rows, expected ", n, " scenarios");
    tables->index[p] = index.read<int64_t>(0, n);
    int64_t prev_end = 0;
    for (size_t i = 0; i < n; ++i) {
      const int64_t b = tables->index[p][2 * i], e = tables->index[p][2 * i + 1];
      TDDM_CHECK(b == prev_end && e >= b && e <= int64_t(pool_rows), index.where(), ": scenario '", ids_[i],
                 "' has rows [", b, ", ", e, ") in a pool of ", pool_rows, " (ranges must be contiguous)");
      prev_end = e;
    }
  }
  for (size_t i = 0; i < n; ++i) {
    TDDM_CHECK(by_id_.emplace(ids_[i], int64_t(i)).second, path, ": duplicate scenario id '", ids_[i], "'");
    num_frames_.push_back(tables->frames[3 * i]);
  }
  tables_ = std::move(tables);
}

ScenarioFile::~ScenarioFile() = default;

int64_t ScenarioFile::index_of(const std::string& id) const {
  auto it = by_id_.find(id);
  return it == by_id_.end() ? -1 : it->second;
}

Scenario ScenarioFile::read(const std::string& id) const {
  const int64_t i = index_of(id);
  TDDM_CHECK(i >= 0, path_, ": no scenario with id '", id, "'");
  return read(size_t(i));
}

Scenario ScenarioFile::read(size_t index) const {
  h5::silence_errors();  // called from worker threads too (HDF5 keeps the setting per thread)
  TDDM_CHECK(index < size(), path_, ": scenario index ", index, " out of range (", size(), " scenarios)");
  const std::string where = cat(path_, ": scenario '", ids_[index], "' (#", index, ")");
  RawScenario raw;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (int p = 0; p < layout::kNumPools; ++p) {
      const int64_t b = tables_->index[p][2 * index], e = tables_->index[p][2 * index + 1];
      raw.rows[p] = e - b;
      for (const h5t::Table& t : tables_->cols[p]) {
        raw.cols[p].emplace_back(size_t(e - b) * t.row_size() * t.elem_size() + 1);
        try {
          t.read_raw(hsize_t(b), hsize_t(e - b), raw.cols[p].back().data());
        } catch (const Error& err) {
          fail(where, ": ", err.what());
        }
      }
    }
  }
  Scenario s;
  s.id = ids_[index];
  s.type = types_[index];
  s.map.name = map_names_[index];
  const int64_t* fr = &tables_->frames[3 * index];
  s.num_frames = fr[0], s.sim_start_frame = fr[1], s.sim_num_steps = fr[2];
  s.dt = tables_->dt[index];
  s.seed = tables_->seed[index];
  raw.geometry.assign(tables_->geometry.begin() + 6 * index, tables_->geometry.begin() + 6 * index + 6);
  TDDM_CHECK(s.num_frames > 0, where, ": key 'scenarios/frames': num_frames ", s.num_frames);
  parse_map(raw, s, where);
  const int64_t* route = raw.col<int64_t>(layout::kRoute, 0);
  s.route_roadblocks.assign(route, route + raw.rows[layout::kRoute]);
  parse_lights(raw, s, where);
  parse_tracks(raw, s, where);
  parse_ego(raw, s, where);
  try {
    validate(s);
    s.map.build_index();
  } catch (const Error& err) {
    fail(path_, ": ", err.what());
  }
  return s;
}

std::vector<Scenario> read_scenarios(const std::string& path) {
  ScenarioFile file(path);
  std::vector<Scenario> out;
  out.reserve(file.size());
  for (size_t i = 0; i < file.size(); ++i) out.push_back(file.read(i));
  return out;
}

}  // namespace tddm::data
