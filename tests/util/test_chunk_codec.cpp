#include <gtest/gtest.h>

#include <numeric>

#include "util/chunk_codec.h"

using namespace tddm;

TEST(ChunkCodec, ShuffleIsHdf5sByteTranspose) {
  // Three 4-byte elements: byte j of element i goes to j * 3 + i.
  const std::vector<uint8_t> in = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  std::vector<uint8_t> out(12), back(12);
  codec::shuffle(in.data(), out.data(), 12, 4);
  EXPECT_EQ(out, (std::vector<uint8_t>{1, 5, 9, 2, 6, 10, 3, 7, 11, 4, 8, 12}));
  codec::unshuffle(out.data(), back.data(), 12, 4);
  EXPECT_EQ(back, in);
  for (size_t e : {1, 2, 3, 8}) {  // every element size, with a trailing partial element
    std::vector<uint8_t> v(8 * e + 3), s(v.size()), r(v.size());
    std::iota(v.begin(), v.end(), 7);
    codec::shuffle(v.data(), s.data(), v.size(), e);
    codec::unshuffle(s.data(), r.data(), v.size(), e);
    EXPECT_EQ(r, v) << e;
  }
}

TEST(ChunkCodec, InflateChecksSizeAndIntegrity) {
  std::vector<uint8_t> raw(10000);
  for (size_t i = 0; i < raw.size(); ++i) raw[i] = uint8_t((i * 7) % 13);
  const std::vector<uint8_t> packed = codec::deflate(raw.data(), raw.size(), 1);
  std::vector<uint8_t> out(raw.size());
  EXPECT_EQ(codec::inflate_exact(packed.data(), packed.size(), out.data(), out.size()), "");
  EXPECT_EQ(out, raw);
  std::vector<uint8_t> small(raw.size() - 1);
  EXPECT_NE(codec::inflate_exact(packed.data(), packed.size(), small.data(), small.size()).find("size mismatch"),
            std::string::npos);
  std::vector<uint8_t> big(raw.size() + 5);
  EXPECT_NE(codec::inflate_exact(packed.data(), packed.size(), big.data(), big.size()).find("size mismatch"),
            std::string::npos);
  EXPECT_EQ(codec::inflate_exact(packed.data(), packed.size() / 2, out.data(), out.size()), "truncated");
  std::vector<uint8_t> bad = packed;
  bad[bad.size() - 2] ^= 0xff;  // the adler32 checksum
  EXPECT_FALSE(codec::inflate_exact(bad.data(), bad.size(), out.data(), out.size()).empty());
}
