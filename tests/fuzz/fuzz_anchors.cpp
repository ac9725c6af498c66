// Anchor files (data/anchors.cpp): count, shape, finite values, metadata attributes.
#include "data/anchors.h"
#include "tests/fuzz/fuzz_common.h"
#include "tests/fuzz/fuzz_h5.h"

using namespace tddm;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const fuzz::H5Image image("fuzz-anchors.h5", data, size);
  fuzz::expect_clean([&] { data::Anchors::load(image.path()); }, image.path());
  return 0;
}
