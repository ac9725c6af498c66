#include "data/h5_table.h"

#include <algorithm>
#include <cstring>

#include "data/chunk_pipeline.h"
#include "util/error.h"
#include "util/memory.h"

namespace tddm::data::h5t {

namespace {
size_t product(const h5::Dims& d) {
  size_t n = 1;
  for (auto v : d) n *= v;
  return n;
}
}  // namespace

AppendTable::AppendTable(const h5::Location& parent, const std::string& name, hid_t type, size_t elem_size,
                         const h5::Dims& row_shape, const TableOptions& opt)
    : type_(type), where_(parent.where(name)), elem_size_(elem_size), row_size_(product(row_shape)),
      row_shape_(row_shape), chunk_rows_(std::max<hsize_t>(1, opt.chunk_rows)) {
  h5::Dims dims{0}, maxdims{H5S_UNLIMITED}, chunk{chunk_rows_};
  for (auto d : row_shape) dims.push_back(d), maxdims.push_back(d), chunk.push_back(d);
  h5::Handle space(H5Screate_simple(int(dims.size()), dims.data(), maxdims.data()), h5::Handle::Kind::Dataspace);
  h5::Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), h5::Handle::Kind::Plist);
  H5Pset_chunk(dcpl.id(), int(chunk.size()), chunk.data());
  if (opt.deflate > 0) {
    H5Pset_shuffle(dcpl.id());
    H5Pset_deflate(dcpl.id(), unsigned(opt.deflate));
    pipeline_ = opt.pipeline;
  }
  hid_t id = H5Dcreate2(parent.id(), name.c_str(), type, space.id(), H5P_DEFAULT, dcpl.id(), H5P_DEFAULT);
  if (id < 0) fail(where_, ": cannot create dataset");
  ds_ = h5::Handle(id, h5::Handle::Kind::Dataset);
  buffer_.resize(chunk_rows_ * row_size_ * elem_size_);
}

AppendTable::~AppendTable() {
  // Only error paths get here without close(): the file is being abandoned, so the rows still
  // buffered are dropped (after a failed submit the buffer may be gone) and the pipeline drained.
  buffered_ = 0;
  try {
    close();
  } catch (...) {
  }
}

void AppendTable::append_raw(const void* rows, size_t n) {
  const auto* src = static_cast<const unsigned char*>(rows);
  const size_t row_bytes = row_size_ * elem_size_;
  while (n > 0) {
    const size_t take = std::min<size_t>(n, chunk_rows_ - buffered_);
    std::memcpy(buffer_.data() + buffered_ * row_bytes, src, take * row_bytes);
    buffered_ += take, src += take * row_bytes, n -= take;
    if (buffered_ == chunk_rows_) write_buffer();
  }
}

void AppendTable::write_buffer() {
  if (buffered_ == 0) return;
  h5::Dims new_dims{rows_ + buffered_}, start{rows_}, count{buffered_};
  for (auto d : row_shape_) new_dims.push_back(d), start.push_back(0), count.push_back(d);
  if (H5Dset_extent(ds_.id(), new_dims.data()) < 0) fail(where_, ": cannot extend dataset");
  if (pipeline_) {
    // The pipeline stores whole chunks: a last, partial one goes out zero-padded.
    const size_t used = buffered_ * row_size_ * elem_size_;
    TDDM_CHECK(buffer_.size() == chunk_rows_ * row_size_ * elem_size_, where_, ": write after a failed write");
    std::fill(buffer_.begin() + std::ptrdiff_t(used), buffer_.end(), 0);
    pipeline_->submit(ds_.id(), start, std::move(buffer_), elem_size_, where_);
    buffer_.assign(chunk_rows_ * row_size_ * elem_size_, 0);
  } else {
    h5::Handle fspace(H5Dget_space(ds_.id()), h5::Handle::Kind::Dataspace);
    H5Sselect_hyperslab(fspace.id(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
    h5::Handle mspace(H5Screate_simple(int(count.size()), count.data(), nullptr), h5::Handle::Kind::Dataspace);
    if (H5Dwrite(ds_.id(), type_, mspace.id(), fspace.id(), H5P_DEFAULT, buffer_.data()) < 0)
      fail(where_, ": write failed");
  }
  rows_ += buffered_;
  buffered_ = 0;
}

void AppendTable::close() {
  if (!ds_.valid()) return;
  write_buffer();
  if (pipeline_) pipeline_->finish();  // its workers hold this dataset's id until then
  ds_.close();
}

Table::Table(const h5::Location& loc, const std::string& name, hid_t type, const char* dtype,
             const h5::Dims& row_shape)
    : type_(type), where_(loc.where(name)) {
  if (!h5::exists(loc, name)) fail(where_, ": dataset missing");
  const std::string stored = h5::dtype_name(loc, name);
  if (stored != dtype) fail(where_, ": dtype ", stored, ", expected ", dtype);
  hid_t id = H5Dopen2(loc.id(), name.c_str(), H5P_DEFAULT);
  if (id < 0) fail(where_, ": cannot open dataset");
  ds_ = h5::Handle(id, h5::Handle::Kind::Dataset);
  dims_ = h5::shape(loc, name);
  h5::Dims trailing(dims_.empty() ? dims_.begin() : dims_.begin() + 1, dims_.end());
  if (dims_.empty() || trailing != row_shape) {
    std::string want = "[N";
    for (auto d : row_shape) want += ", " + std::to_string(d);
    fail(where_, ": shape ", h5::dims_text(dims_), ", expected ", want, "]");
  }
  row_size_ = product(row_shape);
  layout_ = h5::chunk_layout(ds_.id(), type_, dims_);
}

void Table::check_rows_fit(hsize_t n, size_t elem_bytes) const {
  const double bytes = double(n) * double(row_size_) * double(elem_bytes), limit = physical_memory_bytes();
  if (bytes > limit)
    fail(where_, ": ", n, " rows (", bytes / 1e9, " GB) are more than this machine's ", limit / 1e9,
         " GB of memory (corrupt header?)");
}

void Table::read_hdf5(hsize_t row0, hsize_t n, void* out) const {
  h5::read_rows_hdf5(ds_.id(), type_, dims_, layout_, row0, n, out, where_);
}

void Table::read_raw(hsize_t row0, hsize_t n, void* out) const {
  h5::read_rows_guarded(ds_.id(), type_, dims_, layout_, row0, n, out, where_, cache_);
}

void Table::decode_chunk(hsize_t c, std::vector<uint8_t>& out, std::vector<uint8_t>& scratch, int64_t* hdf5_ns) const {
  h5::decode_chunk(ds_.id(), layout_, dims_, c, out, scratch, where_, hdf5_ns);
}

}  // namespace tddm::data::h5t
