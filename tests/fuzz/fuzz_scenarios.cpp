// Scenario files (data/scenario_read.cpp): the index, every table's dtype and shape, and the
// scenarios themselves (map, agents, ego log), read one by one.
#include "data/scenario_io.h"
#include "tests/fuzz/fuzz_common.h"
#include "tests/fuzz/fuzz_h5.h"

using namespace tddm;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const fuzz::H5Image image("fuzz-scenarios.h5", data, size);
  fuzz::expect_clean(
      [&] {
        const data::ScenarioFile file(image.path());
        for (size_t i = 0; i < std::min<size_t>(file.size(), 3); ++i) file.read(i);
      },
      image.path());
  return 0;
}
