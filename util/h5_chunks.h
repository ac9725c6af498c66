// Chunked datasets read without HDF5's filter pipeline. libhdf5 1.10.8 (Debian 12) overflows its
// buffers on some damaged deflate chunks (docs/reliability.md); reading a chunk's stored bytes with
// H5Dread_chunk and undoing shuffle and deflate here, with every size checked, turns that damage
// into a one-line error. It also lets threads decode in parallel outside HDF5's global lock.
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

#include "util/h5.h"

namespace tddm::h5 {

enum class Filter { Shuffle, Deflate };

// The largest chunk decode_chunk decodes. HDF5 caps a chunk at 4 GiB; ours are a few hundred kB. A
// larger one is a damaged header, and must not become an allocation.
constexpr uint64_t kMaxChunkBytes = uint64_t(1) << 30;

// How a dataset is stored, and whether decode_chunk can read it: chunked along axis 0 only (a chunk
// spans whole rows), shuffle and deflate as its only filters, and its element type in the file
// equal to the one asked for (no byte-order or width conversion).
struct ChunkLayout {
  hsize_t chunk_rows = 0;       // 0: not chunked
  bool whole_rows = false;      // chunked along axis 0 only
  std::vector<Filter> filters;  // in the order HDF5 applied them when writing
  bool decodable = false;
  size_t row_bytes = 0;         // bytes of one row of the asked-for type
  // Whole rows and known filters, whatever the element type: each chunk's stored and decoded sizes
  // can be checked here before HDF5 converts it (file_row_bytes: one row in the file's type).
  bool verifiable = false;
  size_t file_row_bytes = 0;
};
ChunkLayout chunk_layout(hid_t dataset, hid_t mem_type, const Dims& dims);

// Chunk c of a decodable dataset: stored bytes read with H5Dread_chunk, filters undone here. `out`
// receives chunk_rows * row_bytes bytes; `scratch` is a second buffer. `where` names the dataset in
// errors ("file: 'name'"). HDF5's share of the time is added to *hdf5_ns when given.
void decode_chunk(hid_t dataset, const ChunkLayout& layout, const Dims& dims, hsize_t c, std::vector<uint8_t>& out,
                  std::vector<uint8_t>& scratch, const std::string& where, int64_t* hdf5_ns = nullptr);

// The chunk a reader decoded last, kept for its next read of nearby rows.
struct ChunkCache {
  std::vector<uint8_t> decoded, scratch;
  hsize_t chunk = ~hsize_t(0);  // none yet
};

// Rows [row0, row0 + n) of a dataset in mem_type into out: chunk by chunk through decode_chunk
// (with `cache`) when the layout is decodable, else through read_rows_hdf5.
void read_rows_guarded(hid_t dataset, hid_t mem_type, const Dims& dims, const ChunkLayout& layout, hsize_t row0,
                       hsize_t n, void* out, const std::string& where, ChunkCache& cache);
// The same, for a one-off read: the layout looked up, no cache kept.
void read_rows_guarded(hid_t dataset, hid_t mem_type, const Dims& dims, hsize_t row0, hsize_t n, void* out,
                       const std::string& where);
// A compact dataset (data inside its object header) whose stored size is not its elements x element
// size is refused: libhdf5 1.10.8 copies from the compact buffer whatever its size, and from a null
// one when the size is 0 (the scenes fuzzer's SEGV of 2026-12-24). Other layouts pass; every H5Dread
// of ours goes through here first.
void check_compact_storage(hid_t dataset, const std::string& where);

// The same rows through H5Dread: HDF5's own filters and type conversion, for any layout. A
// verifiable layout has every chunk of the rows decoded here first, so that a chunk whose size does
// not match its rows is our error, not a read past libhdf5's buffer (it trusts the chunk index).
void read_rows_hdf5(hid_t dataset, hid_t mem_type, const Dims& dims, const ChunkLayout& layout, hsize_t row0,
                    hsize_t n, void* out, const std::string& where);
// The same, the layout looked up.
void read_rows_hdf5(hid_t dataset, hid_t mem_type, const Dims& dims, hsize_t row0, hsize_t n, void* out,
                    const std::string& where);

}  // namespace tddm::h5
