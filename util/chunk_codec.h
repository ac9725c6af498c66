// HDF5's shuffle and deflate filters, done here instead of inside the HDF5 library. Debian's HDF5 is
// built thread-safe with one global lock, so chunks that HDF5 decompresses are decompressed one at a
// time however many loader workers there are; reading the stored bytes (H5Dread_chunk, quick, under
// the lock) and decoding them here (outside it) lets workers decode in parallel.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tddm::codec {

// The byte shuffle: element i's byte j moves to position j * n + i (n = elements). unshuffle undoes it.
void shuffle(const uint8_t* in, uint8_t* out, size_t bytes, size_t elem_size);
void unshuffle(const uint8_t* in, uint8_t* out, size_t bytes, size_t elem_size);

// zlib-format inflate of src into exactly dst_bytes; returns an empty string on success, else why
// it failed ("truncated", "corrupt data", "size mismatch: ...").
std::string inflate_exact(const uint8_t* src, size_t src_bytes, uint8_t* dst, size_t dst_bytes);

// zlib-format deflate (what HDF5's deflate filter stores).
std::vector<uint8_t> deflate(const uint8_t* src, size_t bytes, int level);

}  // namespace tddm::codec
