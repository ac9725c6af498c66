// Scene-tensor files (data/scene_dataset.cpp): attributes, ids, every key's shape and chunking, and the
// chunks themselves decoded both ways (HDF5's filters, and the raw bytes inflated here).
#include "data/scene_dataset.h"
#include "tests/fuzz/fuzz_common.h"
#include "tests/fuzz/fuzz_h5.h"

using namespace tddm;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const fuzz::H5Image image("fuzz-scenes.h5", data, size);
  fuzz::expect_clean(
      [&] {
        const data::SceneDataset ds(image.path());
        for (int64_t c = 0; c < std::min<int64_t>(ds.num_chunks(), 2); ++c) {
          ds.read_chunk(c, data::ChunkReadMode::Raw);
          ds.read_chunk(c, data::ChunkReadMode::Hdf5);
        }
        if (ds.size() > 0) ds.read(ds.size() - 1);
      },
      image.path());
  return 0;
}
