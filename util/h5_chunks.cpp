#include "util/h5_chunks.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "util/chunk_codec.h"
#include "util/error.h"

namespace tddm::h5 {

namespace {

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

size_t row_elements(const Dims& dims) {
  size_t n = 1;
  for (size_t d = 1; d < dims.size(); ++d) n *= size_t(dims[d]);
  return n;
}

}  // namespace

ChunkLayout chunk_layout(hid_t dataset, hid_t mem_type, const Dims& dims) {
  ChunkLayout l;
  l.row_bytes = row_elements(dims) * H5Tget_size(mem_type);
  Handle dcpl(H5Dget_create_plist(dataset), Handle::Kind::Plist);
  if (dims.empty() || H5Pget_layout(dcpl.id()) != H5D_CHUNKED) return l;
  Dims chunk(dims.size());
  if (H5Pget_chunk(dcpl.id(), int(chunk.size()), chunk.data()) != int(chunk.size())) return l;
  l.chunk_rows = chunk[0];
  l.whole_rows = chunk[0] > 0;
  for (size_t d = 1; d < chunk.size(); ++d) l.whole_rows = l.whole_rows && chunk[d] == dims[d];
  bool known_filters = true;
  const int n = H5Pget_nfilters(dcpl.id());
  for (int i = 0; i < n; ++i) {
    unsigned flags = 0, config = 0;
    size_t nelem = 8;
    unsigned values[8];
    char name[64];
    const H5Z_filter_t f = H5Pget_filter2(dcpl.id(), unsigned(i), &flags, &nelem, values, sizeof(name), name, &config);
    if (f == H5Z_FILTER_SHUFFLE) l.filters.push_back(Filter::Shuffle);
    else if (f == H5Z_FILTER_DEFLATE) l.filters.push_back(Filter::Deflate);
    else known_filters = false;  // some other filter (or a damaged pipeline message): HDF5's path
  }
  Handle file_type(H5Dget_type(dataset), Handle::Kind::Datatype);
  l.verifiable = l.whole_rows && known_filters && file_type.valid() && H5Tget_size(file_type.id()) > 0;
  if (l.verifiable) l.file_row_bytes = row_elements(dims) * H5Tget_size(file_type.id());
  l.decodable = l.verifiable && H5Tequal(file_type.id(), mem_type) > 0;
  return l;
}

void decode_chunk(hid_t dataset, const ChunkLayout& layout, const Dims& dims, hsize_t c, std::vector<uint8_t>& out,
                  std::vector<uint8_t>& scratch, const std::string& where, int64_t* hdf5_ns) {
  TDDM_CHECK(layout.decodable, where, ": chunks not decodable here (layout, filters or element type)");
  const hsize_t cr = layout.chunk_rows, rows = dims[0];
  if (c >= (rows + cr - 1) / cr) fail(where, ": chunk ", c, " out of range");
  if (layout.row_bytes == 0) return out.clear();  // rows of no elements
  if (cr > kMaxChunkBytes / layout.row_bytes)
    fail(where, ": chunks of ", cr, " rows of ", layout.row_bytes, " bytes (more than 1 GiB) are refused");
  const size_t chunk_bytes = size_t(cr) * layout.row_bytes;
  const std::string what = cat(where, ": chunk of rows [", c * cr, ", ", std::min(rows, (c + 1) * cr), ")");
  Dims offset(dims.size(), 0);
  offset[0] = c * cr;
  // HDF5's share of the time, counted on every way out.
  struct Hdf5Time {
    int64_t* total;
    int64_t t0 = now_ns();
    void stop() {
      if (total) *total += now_ns() - t0;
      total = nullptr;
    }
    ~Hdf5Time() { stop(); }
  } hdf5_time{hdf5_ns};
  // The size the chunk index records: H5Dget_chunk_storage_size reports the nominal size for
  // unfiltered chunks, which hides a chunk stored shorter than its rows.
  hsize_t stored = 0;
  haddr_t address = HADDR_UNDEF;
  unsigned index_mask = 0;
  if (H5Dget_chunk_info_by_coord(dataset, offset.data(), &index_mask, &address, &stored) < 0)
    fail(what, ": cannot locate the chunk");
  if (address == HADDR_UNDEF || stored == 0) {  // never written: HDF5's fill value, zero
    out.assign(chunk_bytes, 0);
    return;
  }
  // Deflate never stores more than its input plus a small overhead; anything larger is damage (and
  // must not become an allocation).
  if (stored > chunk_bytes + chunk_bytes / 1000 + 1024)
    fail(what, ": stored size of ", stored, " bytes is impossible for ", chunk_bytes, " bytes of rows");
  out.resize(stored);
  uint32_t mask = 0;
  const herr_t read = H5Dread_chunk(dataset, H5P_DEFAULT, offset.data(), &mask, out.data());
  hdf5_time.stop();
  if (read < 0) fail(what, ": cannot read (truncated file?)");
  // Undo the filters in reverse order, skipping those HDF5 marked as not applied to this chunk.
  for (int i = int(layout.filters.size()) - 1; i >= 0; --i) {
    if (mask & (1u << i)) continue;
    scratch.resize(chunk_bytes);
    if (layout.filters[size_t(i)] == Filter::Deflate) {
      const std::string err = codec::inflate_exact(out.data(), out.size(), scratch.data(), chunk_bytes);
      if (!err.empty()) fail(what, ": ", err);
    } else {
      if (out.size() != chunk_bytes) fail(what, ": stored ", out.size(), " bytes, expected ", chunk_bytes);
      const size_t elem = layout.row_bytes / std::max<size_t>(1, row_elements(dims));
      codec::unshuffle(out.data(), scratch.data(), chunk_bytes, elem);
    }
    out.swap(scratch);
  }
  if (out.size() != chunk_bytes) fail(what, ": decoded ", out.size(), " bytes, expected ", chunk_bytes);
}

namespace {
void check_rows(const Dims& dims, hsize_t row0, hsize_t n, const std::string& where) {
  const hsize_t rows = dims.empty() ? 0 : dims[0];
  if (row0 > rows || n > rows - row0) fail(where, ": rows [", row0, ", ", row0 + n, ") out of range (", rows, " rows)");
}

// Decodes (and drops) every chunk of rows [row0, row0 + n) in the file's own type: decode_chunk
// checks the stored and decoded sizes against the rows, which HDF5's conversion path does not.
void verify_chunks(hid_t dataset, const ChunkLayout& layout, const Dims& dims, hsize_t row0, hsize_t n,
                   const std::string& where) {
  ChunkLayout in_file = layout;
  in_file.row_bytes = layout.file_row_bytes;
  in_file.decodable = true;
  std::vector<uint8_t> decoded, scratch;
  const hsize_t cr = layout.chunk_rows;
  for (hsize_t c = row0 / cr; c * cr < row0 + n; ++c) decode_chunk(dataset, in_file, dims, c, decoded, scratch, where);
}
}  // namespace

void read_rows_hdf5(hid_t dataset, hid_t mem_type, const Dims& dims, const ChunkLayout& layout, hsize_t row0,
                    hsize_t n, void* out, const std::string& where) {
  check_rows(dims, row0, n, where);
  if (n == 0) return;
  if (layout.verifiable) verify_chunks(dataset, layout, dims, row0, n, where);
  read_rows_hdf5(dataset, mem_type, dims, row0, n, out, where);
}

void check_compact_storage(hid_t dataset, const std::string& where) {
  Handle dcpl(H5Dget_create_plist(dataset), Handle::Kind::Plist);
  if (!dcpl.valid() || H5Pget_layout(dcpl.id()) != H5D_COMPACT) return;
  Handle type(H5Dget_type(dataset), Handle::Kind::Datatype), space(H5Dget_space(dataset), Handle::Kind::Dataspace);
  if (!type.valid() || !space.valid()) fail(where, ": cannot read the datatype or dataspace (corrupt header?)");
  if (H5Tis_variable_str(type.id()) > 0 || H5Tget_class(type.id()) == H5T_VLEN) return;  // sizes live in the heap
  const hssize_t n = H5Sget_simple_extent_npoints(space.id());
  const size_t elem = H5Tget_size(type.id());
  const hsize_t stored = H5Dget_storage_size(dataset);
  if (n < 0 || double(stored) != double(n) * double(elem))
    fail(where, ": compact data of ", stored, " bytes for ", n, " elements of ", elem, " bytes (corrupt header?)");
}

void read_rows_hdf5(hid_t dataset, hid_t mem_type, const Dims& dims, hsize_t row0, hsize_t n, void* out,
                    const std::string& where) {
  check_rows(dims, row0, n, where);
  if (n == 0) return;
  check_compact_storage(dataset, where);
  Dims start(dims.size(), 0), count = dims;
  start[0] = row0, count[0] = n;
  Handle fspace(H5Dget_space(dataset), Handle::Kind::Dataspace);
  H5Sselect_hyperslab(fspace.id(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle mspace(H5Screate_simple(int(count.size()), count.data(), nullptr), Handle::Kind::Dataspace);
  if (H5Dread(dataset, mem_type, mspace.id(), fspace.id(), H5P_DEFAULT, out) < 0)
    fail(where, ": read of rows [", row0, ", ", row0 + n, ") failed (corrupt or truncated data)");
}

void read_rows_guarded(hid_t dataset, hid_t mem_type, const Dims& dims, const ChunkLayout& layout, hsize_t row0,
                       hsize_t n, void* out, const std::string& where, ChunkCache& cache) {
  if (!layout.decodable) return read_rows_hdf5(dataset, mem_type, dims, layout, row0, n, out, where);
  check_rows(dims, row0, n, where);
  auto* dst = static_cast<uint8_t*>(out);
  const hsize_t cr = layout.chunk_rows;
  for (hsize_t r = row0; r < row0 + n;) {
    const hsize_t c = r / cr, end = std::min(row0 + n, (c + 1) * cr);
    if (c != cache.chunk) {
      cache.chunk = ~hsize_t(0);  // stays unset if decoding throws
      decode_chunk(dataset, layout, dims, c, cache.decoded, cache.scratch, where);
      cache.chunk = c;
    }
    std::memcpy(dst, cache.decoded.data() + (r - c * cr) * layout.row_bytes, (end - r) * layout.row_bytes);
    dst += (end - r) * layout.row_bytes, r = end;
  }
}

void read_rows_guarded(hid_t dataset, hid_t mem_type, const Dims& dims, hsize_t row0, hsize_t n, void* out,
                       const std::string& where) {
  ChunkCache cache;
  read_rows_guarded(dataset, mem_type, dims, chunk_layout(dataset, mem_type, dims), row0, n, out, where, cache);
}

}  // namespace tddm::h5
