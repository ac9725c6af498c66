#include "util/chunk_codec.h"

#include <zlib.h>

#include <algorithm>

#include "util/error.h"

namespace tddm::codec {

namespace {

// One pass over the elements, E output (or input) streams: the compiler unrolls the inner loop.
template <size_t E>
void shuffle_fixed(const uint8_t* in, uint8_t* out, size_t n) {
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < E; ++j) out[j * n + i] = in[i * E + j];
}

template <size_t E>
void unshuffle_fixed(const uint8_t* in, uint8_t* out, size_t n) {
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < E; ++j) out[i * E + j] = in[j * n + i];
}

}  // namespace

void shuffle(const uint8_t* in, uint8_t* out, size_t bytes, size_t elem_size) {
  const size_t n = bytes / elem_size;
  switch (elem_size) {
    case 1: std::copy(in, in + n, out); break;
    case 4: shuffle_fixed<4>(in, out, n); break;
    case 8: shuffle_fixed<8>(in, out, n); break;
    default:
      for (size_t j = 0; j < elem_size; ++j)
        for (size_t i = 0; i < n; ++i) out[j * n + i] = in[i * elem_size + j];
  }
  for (size_t k = n * elem_size; k < bytes; ++k) out[k] = in[k];  // a trailing partial element stays put
}

void unshuffle(const uint8_t* in, uint8_t* out, size_t bytes, size_t elem_size) {
  const size_t n = bytes / elem_size;
  switch (elem_size) {
    case 1: std::copy(in, in + n, out); break;
    case 4: unshuffle_fixed<4>(in, out, n); break;
    case 8: unshuffle_fixed<8>(in, out, n); break;
    default:
      for (size_t j = 0; j < elem_size; ++j)
        for (size_t i = 0; i < n; ++i) out[i * elem_size + j] = in[j * n + i];
  }
  for (size_t k = n * elem_size; k < bytes; ++k) out[k] = in[k];
}

std::string inflate_exact(const uint8_t* src, size_t src_bytes, uint8_t* dst, size_t dst_bytes) {
  z_stream zs{};
  if (inflateInit(&zs) != Z_OK) return "zlib initialisation failed";
  zs.next_in = const_cast<Bytef*>(src);
  zs.avail_in = uInt(src_bytes);
  zs.next_out = dst;
  zs.avail_out = uInt(dst_bytes);
  const int rc = inflate(&zs, Z_FINISH);
  const size_t produced = dst_bytes - zs.avail_out;
  inflateEnd(&zs);
  if (rc == Z_STREAM_END) {
    if (produced != dst_bytes) return cat("size mismatch: ", produced, " bytes decoded, expected ", dst_bytes);
    return "";
  }
  if (rc == Z_DATA_ERROR) return "corrupt data";
  if (rc == Z_BUF_ERROR && zs.avail_out == 0) return cat("size mismatch: more than ", dst_bytes, " bytes");
  return "truncated";
}

std::vector<uint8_t> deflate(const uint8_t* src, size_t bytes, int level) {
  uLongf cap = compressBound(uLong(bytes));
  std::vector<uint8_t> out(cap);
  if (compress2(out.data(), &cap, src, uLong(bytes), level) != Z_OK) fail("deflate failed");
  out.resize(cap);
  return out;
}

}  // namespace tddm::codec
