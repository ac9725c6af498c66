// tddm bench data: the feature builder's time per call, scenario file write and read, and the
// training loader's samples/s per worker count and chunk-decoding mode.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "bench/timing.h"

namespace tddm::bench {

struct DataBenchOptions {
  std::string data;                 // scene-tensor file to load (empty: a temporary one from grid scenarios)
  std::vector<int> workers{1, 2};   // loader worker counts
  std::vector<std::string> modes{"raw", "hdf5"};  // chunk decoding: ours outside HDF5's lock, or HDF5's
  int batch = 64;
  int batches = 30;                 // batches timed per loader measurement
  bool augment = false;
  int scenarios = 200;              // grid scenarios in the temporary dataset
  int io_scenarios = 300;           // scenarios written in the file I/O figure
  TimingOptions timing;
};

struct BuildSceneFigure {
  double us_per_call;
  size_t lanes;
  int agents;
};

struct ScenarioIoFigure {
  int written;
  double write_ms, read_ms, kb_each;  // per scenario; read: random access
};

struct LoaderRow {
  std::string mode;
  int workers;
  double samples_per_s;
  double decode_ms_per_sample;
  double in_hdf5;  // share of decoding time inside HDF5's lock
  // With a share s of decoding serialized, n workers decode at most 1 / (s + (1 - s) / n) x faster.
  double max_gain(int n) const { return 1.0 / (in_hdf5 + (1 - in_hdf5) / n); }
};

struct DataBench {
  BuildSceneFigure build_scene;
  ScenarioIoFigure scenario_io;
  std::string loaded;  // the dataset the loader read ("grid scenes" for the temporary one)
  int64_t samples = 0, chunk_samples = 0;
  std::vector<LoaderRow> loader;
};

// Temporary files live in a folder of the system's temporary directory, removed on return.
DataBench run_data_bench(const DataBenchOptions& o);

// A scene-tensor file at `out` from `scenarios` grid scenarios (samples every 10 frames): the loader's
// input when the user gives none. Returns the sample count.
int64_t write_grid_scene_dataset(int scenarios, const std::string& dir, const std::string& out);

}  // namespace tddm::bench
