// nuplan-devkit's metric fixtures (tests/data/nuplan_fixtures/, from the devkit's own metric tests):
// a fixture's scene read into our types, the statistics of its metric computed with the parameters
// the devkit's test passes, and that test's comparison. Where a devkit metric is the computation our
// CLS metrics make, our function computes it (collisions, TTC); docs/simulation.md ("Conformance with
// nuplan-devkit's fixtures") lists what is reproduced and every difference found.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/sim_log.h"

namespace tddm::sim::nuplan {

// One fixture file. Ego states are at the rear axle, velocity and acceleration in the ego's frame
// (the devkit's EgoState.build_from_rear_axle, no angular velocity); agents carry the box centre pose
// and their speed along their heading (the devkit's from_scene_to_tracked_objects).
struct Fixture {
  std::string path;    // for error messages
  std::string metric;  // the fixture's folder name under json/ (the devkit metric it tests)
  std::vector<int64_t> time_us;                 // one per ego state
  std::vector<data::EgoState> ego;              // `ego`, then `ego_future_states`
  std::vector<std::vector<AgentFrame>> agents;  // `world`, then `world_future_states`
  std::vector<int64_t> expert_time_us;
  std::vector<data::EgoState> expert;           // `expert_ego_states` (empty if absent)
  double database_interval = 0.5;               // s: the mock scenario's time step
  nlohmann::json metric_parameters = nlohmann::json::object();
  nlohmann::json expected;                      // list of result objects (a single one is wrapped)
  bool expected_is_list = false;                // as the file writes it (output mirrors it)
};

struct Statistic {
  std::string type;  // MAX, MIN, MEAN, P90, BOOLEAN, COUNT, VALUE, RATIO
  double value = 0;  // BOOLEAN: 0 or 1
};

struct TimeSeries {
  std::vector<int64_t> time_us;
  std::vector<double> values;
};

// One of the devkit's MetricStatistics: its statistics in order and its time series, if it has one.
struct MetricResult {
  std::vector<Statistic> statistics;
  std::optional<TimeSeries> time_series;
};

// Reads a fixture; `metric` empty = the file's folder name. Bad input: a one-line error naming the
// file and key.
Fixture read_fixture(const std::string& path, const std::string& metric = "");

// Facts only nuPlan's map gives (its lane-change metric and intersection layer): whether they
// change a result is tested by computing it under every combination.
struct MapFacts {
  bool ego_in_multiple_lanes = false;  // not within one lane or connected lanes, or off the drivable area
  bool ego_in_intersection = false;    // the ego's rear axle in an intersection
};

// Every fixture folder this module knows, and for each the devkit metric, the test's parameters and,
// for metrics that read the map, why it cannot be reproduced here.
struct MetricInfo {
  std::string folder, devkit_class, parameters;
  std::string needs_map;  // "" when computable without the map
  std::string note = "";  // what to know about the devkit test's own expectation, if anything
};
const std::vector<MetricInfo>& metric_table();
const MetricInfo& metric_info(const std::string& folder, const std::string& path);

// The devkit's results for the fixture's metric under the given map facts.
std::vector<MetricResult> compute(const Fixture& f, const MapFacts& facts);
// The same, checked to be one result under every combination of map facts: throws naming the file
// when the metric reads the map or when the facts would change the result.
std::vector<MetricResult> compute(const Fixture& f);

// The devkit test's comparison (each statistic with np.isclose(expected, value, atol=1e-2), types
// equal; time series, where expected gives one, with equal time stamps and values rounded to 2
// decimals equal): one line per mismatch, empty when it passes.
std::vector<std::string> compare(const Fixture& f, const std::vector<MetricResult>& results);

// The results in the fixture's `expected` layout: {"statistics": [[TYPE, value], ...],
// "time_series": {...}} (a list of those if the fixture's is a list; time_series only where the
// fixture has that key, values rounded to 2 decimals as the devkit compares them; non-finite values
// written as Python does, Infinity).
std::string results_to_json(const Fixture& f, const std::vector<MetricResult>& results);

// The devkit's numeric helpers, exposed for tests.
// np.nanpercentile(values, 90, method='closest_observation') as numpy 1.23 computes it.
double p90_closest_observation(std::vector<double> values);
// scipy.signal.savgol_filter(x, window, order, deriv, delta, mode='interp'): our savgol() where it is
// the same filter (odd windows, or a window as long as x); an even window shorter than x evaluates
// its interior samples half a sample off centre, as scipy does.
std::vector<double> scipy_savgol(const std::vector<double>& x, int window, int order, int deriv, double delta);

}  // namespace tddm::sim::nuplan
