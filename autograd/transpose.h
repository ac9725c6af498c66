// Matrix transposes through registers: whole L x L blocks (L = the vector width: 8 floats or 4
// doubles with AVX2, 16 or 8 with AVX-512) are loaded as L vectors, transposed in registers (Eigen's ptranspose) and
// stored as L vectors; the edges go element by element. 2-2.5x a plain strided loop at the mixers'
// shapes (tokens x channels of 24 x 48). Each element is one copy or one add: exact, and so
// independent of how the caller splits the work.
#pragma once
#include <Eigen/Core>
#include <cstdint>

namespace tddm::ag {

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wignored-attributes"  // PacketBlock of a vector type, as in Eigen itself

// dst [cols, rows] (row stride ld_dst) = scale * src^T, or += when Acc; src [rows, cols] (row stride
// ld_src).
template <class T, bool Acc>
void transpose_into(const T* src, int64_t ld_src, int64_t rows, int64_t cols, T* dst, int64_t ld_dst, T scale = T(1)) {
  namespace ei = Eigen::internal;
  using P = typename ei::packet_traits<T>::type;
  constexpr int64_t L = ei::packet_traits<T>::size;
  const P s = ei::pset1<P>(scale);
  const int64_t rows_l = rows / L * L, cols_l = cols / L * L;
  for (int64_t r = 0; r < rows_l; r += L)
    for (int64_t c = 0; c < cols_l; c += L) {
      ei::PacketBlock<P, int(L)> blk;
      for (int64_t i = 0; i < L; ++i) blk.packet[i] = ei::pmul(s, ei::ploadu<P>(src + (r + i) * ld_src + c));
      ei::ptranspose(blk);
      for (int64_t i = 0; i < L; ++i) {
        T* d = dst + (c + i) * ld_dst + r;
        ei::pstoreu(d, Acc ? ei::padd(ei::ploadu<P>(d), blk.packet[i]) : blk.packet[i]);
      }
    }
  for (int64_t c = 0; c < cols; ++c)  // the edges: rows past the last block, or every row of an edge column
    for (int64_t r = c < cols_l ? rows_l : 0; r < rows; ++r) {
      T& d = dst[c * ld_dst + r];
      d = Acc ? d + scale * src[r * ld_src + c] : scale * src[r * ld_src + c];
    }
}

#pragma GCC diagnostic pop

}  // namespace tddm::ag
