// Row tables on top of util/h5.h for the data formats: a chunked dataset that grows by appending rows
// (written in whole chunks, so HDF5 compresses each chunk exactly once), and an open dataset that
// serves many row-range reads without reopening. Rows run along axis 0; a row has a fixed shape.
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "util/h5.h"
#include "util/h5_chunks.h"

namespace tddm::data {
class ChunkPipeline;
}

namespace tddm::data::h5t {

// The HDF5 native type for an element type.
template <class T>
hid_t native_type() {
  if constexpr (std::is_same_v<T, float>) return H5T_NATIVE_FLOAT;
  else if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  else if constexpr (std::is_same_v<T, int64_t>) return H5T_NATIVE_INT64;
  else if constexpr (std::is_same_v<T, uint64_t>) return H5T_NATIVE_UINT64;
  else if constexpr (std::is_same_v<T, uint8_t>) return H5T_NATIVE_UINT8;
  else static_assert(sizeof(T) == 0, "unsupported element type");
}

// The name used in file-format docs and error messages ("float32", "int64", "uint8", ...).
template <class T>
const char* dtype_of() {
  if constexpr (std::is_same_v<T, float>) return "float32";
  else if constexpr (std::is_same_v<T, double>) return "float64";
  else if constexpr (std::is_same_v<T, int64_t>) return "int64";
  else if constexpr (std::is_same_v<T, uint64_t>) return "uint64";
  else if constexpr (std::is_same_v<T, uint8_t>) return "uint8";
}

struct TableOptions {
  hsize_t chunk_rows = 4096;
  int deflate = 1;  // zlib level, 0 = none (then no shuffle either)
  // When set (and deflate > 0), full chunks are shuffled and deflated on the pipeline's threads
  // (at the pipeline's level) instead of inside HDF5. It must outlive the table.
  ChunkPipeline* pipeline = nullptr;
};

// A dataset of shape [rows, row_shape...] that grows as rows are appended. close() (or the
// destructor) writes the last, partial chunk.
class AppendTable {
 public:
  AppendTable() = default;
  AppendTable(const h5::Location& parent, const std::string& name, hid_t type, size_t elem_size,
              const h5::Dims& row_shape, const TableOptions& opt);
  AppendTable(AppendTable&&) = default;
  AppendTable& operator=(AppendTable&&) = default;
  ~AppendTable();

  template <class T>
  static AppendTable create(const h5::Location& parent, const std::string& name, const h5::Dims& row_shape,
                            const TableOptions& opt = {}) {
    return AppendTable(parent, name, native_type<T>(), sizeof(T), row_shape, opt);
  }
  // Appends n rows (n * row_size elements of the table's type).
  void append_raw(const void* rows, size_t n);
  template <class T>
  void append(const T* rows, size_t n) { append_raw(rows, n); }
  template <class T>
  void append(const std::vector<T>& values) { append_raw(values.data(), values.size() / row_size_); }
  void close();
  hsize_t rows() const { return rows_ + buffered_; }  // appended so far, buffered included
  size_t row_size() const { return row_size_; }

 private:
  void write_buffer();
  h5::Handle ds_;
  hid_t type_ = -1;
  std::string where_;
  size_t elem_size_ = 0, row_size_ = 1;
  h5::Dims row_shape_;
  hsize_t chunk_rows_ = 0, rows_ = 0;
  ChunkPipeline* pipeline_ = nullptr;
  std::vector<unsigned char> buffer_;  // pending rows, at most one chunk
  size_t buffered_ = 0;
};

// An open dataset for repeated reads of row ranges. Not synchronized: callers serialize, except
// for decode_chunk and read_hdf5, which keep no state of their own (HDF5 serializes itself).
class Table {
 public:
  Table() = default;
  // Opens `name` under `loc` and checks its dtype and trailing shape (row_shape); throws naming the
  // file and dataset otherwise.
  template <class T>
  static Table open(const h5::Location& loc, const std::string& name, const h5::Dims& row_shape) {
    return Table(loc, name, native_type<T>(), dtype_of<T>(), row_shape);
  }
  hsize_t rows() const { return dims_.empty() ? 0 : dims_[0]; }
  const h5::Dims& dims() const { return dims_; }
  size_t row_size() const { return row_size_; }
  size_t elem_size() const { return H5Tget_size(type_); }
  const std::string& where() const { return where_; }
  hid_t id() const { return ds_.id(); }
  const h5::ChunkLayout& layout() const { return layout_; }
  // Reads rows [row0, row0 + n) into out (n * row_size elements). Decodable tables are read chunk
  // by chunk with decode_chunk (the last chunk kept for the next read): libhdf5 1.10's filter
  // pipeline overflows its buffers on some damaged chunks, and our decoder checks every size.
  void read_raw(hsize_t row0, hsize_t n, void* out) const;
  // The same rows through H5Dread, HDF5's own filters and type conversion, for any layout.
  void read_hdf5(hsize_t row0, hsize_t n, void* out) const;
  // Chunk c of a decodable table, decoded (util/h5_chunks.h): chunk_rows * row bytes in `out`.
  void decode_chunk(hsize_t c, std::vector<uint8_t>& out, std::vector<uint8_t>& scratch,
                    int64_t* hdf5_ns = nullptr) const;
  template <class T>
  std::vector<T> read(hsize_t row0, hsize_t n) const {
    check_rows_fit(n, sizeof(T));  // the row range: read_raw's check
    std::vector<T> out(n * row_size_);
    read_raw(row0, n, out.data());
    return out;
  }

 private:
  Table(const h5::Location& loc, const std::string& name, hid_t type, const char* dtype, const h5::Dims& row_shape);
  // n rows of elem_bytes-sized elements fit in this machine's memory: a damaged header's row count
  // must be a named error before it becomes an allocation.
  void check_rows_fit(hsize_t n, size_t elem_bytes) const;
  h5::Handle ds_;
  hid_t type_ = -1;
  std::string where_;
  h5::Dims dims_;
  size_t row_size_ = 1;
  h5::ChunkLayout layout_;
  mutable h5::ChunkCache cache_;  // the chunk read_raw decoded last
};

}  // namespace tddm::data::h5t
