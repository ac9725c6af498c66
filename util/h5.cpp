#include "util/h5.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <type_traits>

#include "util/error.h"
#include "util/h5_chunks.h"
#include "util/h5_headers.h"
#include "util/memory.h"

namespace tddm::h5 {

void silence_errors() {
  // Thread-safe HDF5 keeps the error-printing setting per thread: each thread that calls HDF5 (the
  // chunk writers and readers too) switches it off once, or a failed write prints HDF5's own stack.
  thread_local bool silenced = false;
  if (!silenced) H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr), silenced = true;
}

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    close();
    id_ = o.id_;
    kind_ = o.kind_;
    o.id_ = -1;
  }
  return *this;
}

void Handle::close() {
  if (id_ < 0) return;
  switch (kind_) {
    case Kind::File: H5Fclose(id_); break;
    case Kind::Group: H5Gclose(id_); break;
    case Kind::Dataset: H5Dclose(id_); break;
    case Kind::Dataspace: H5Sclose(id_); break;
    case Kind::Datatype: H5Tclose(id_); break;
    case Kind::Attribute: H5Aclose(id_); break;
    case Kind::Plist: H5Pclose(id_); break;
  }
  id_ = -1;
}

std::string Location::where(const std::string& name) const {
  return cat(file_, ": '", path_.empty() ? name : path_ + "/" + name, "'");
}

namespace {

// Registered memory images, by the path they stand in for (register_file_image).
struct FileImages {
  std::mutex mutex;
  std::map<std::string, std::vector<uint8_t>> by_path;
};
FileImages& file_images() {
  static FileImages images;
  return images;
}

// Opens a registered image through HDF5's core driver (HDF5 copies the bytes); -1 if none is.
hid_t open_registered_image(const std::string& path) {
  FileImages& images = file_images();
  std::lock_guard<std::mutex> lock(images.mutex);
  const auto it = images.by_path.find(path);
  if (it == images.by_path.end()) return -1;
  const std::vector<uint8_t>& bytes = it->second;
  if (bytes.empty()) fail(path, ": not an HDF5 file (or truncated)");
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), Handle::Kind::Plist);
  if (H5Pset_fapl_core(fapl.id(), 64 * 1024, 0) < 0 ||
      H5Pset_file_image(fapl.id(), const_cast<uint8_t*>(bytes.data()), bytes.size()) < 0)
    fail(path, ": cannot set up the in-memory image");
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.id());
  if (id < 0) fail(path, ": not an HDF5 file (or truncated)");
  return id;
}

}  // namespace

bool read_file_bytes(const std::string& path, uint64_t offset, void* dst, size_t n) {
  {
    FileImages& images = file_images();
    std::lock_guard<std::mutex> lock(images.mutex);
    const auto it = images.by_path.find(path);
    if (it != images.by_path.end()) {
      const std::vector<uint8_t>& bytes = it->second;
      if (offset > bytes.size() || n > bytes.size() - offset) return false;
      std::memcpy(dst, bytes.data() + offset, n);
      return true;
    }
  }
  std::ifstream in(path, std::ios::binary);
  if (!in || !in.seekg(std::streamoff(offset))) return false;
  in.read(static_cast<char*>(dst), std::streamsize(n));
  return size_t(in.gcount()) == n;
}

void register_file_image(const std::string& path, std::vector<uint8_t> bytes) {
  FileImages& images = file_images();
  std::lock_guard<std::mutex> lock(images.mutex);
  images.by_path[path] = std::move(bytes);
}

void unregister_file_image(const std::string& path) {
  FileImages& images = file_images();
  std::lock_guard<std::mutex> lock(images.mutex);
  images.by_path.erase(path);
}

namespace {
// The root group's header (and an old-style root's local heap) before any name is looked up in it.
File checked(File f) {
  check_group_header(f.root());
  return f;
}
}  // namespace

File File::open_read(const std::string& path) {
  silence_errors();
  if (const hid_t image = open_registered_image(path); image >= 0) return checked(File(Handle(image, Handle::Kind::File), path));
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) fail(path, ": cannot open (no such file or not readable)");
    std::fclose(f);
    fail(path, ": not an HDF5 file (or truncated)");
  }
  hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) fail(path, ": cannot open as HDF5");
  return checked(File(Handle(id, Handle::Kind::File), path));
}

File File::create(const std::string& path) {
  silence_errors();
  // HDF5 1.8's file format: its superblock and object headers carry checksums, which the reader
  // verifies before it parses a header, so a damaged attribute or dataset header is refused
  // instead of reaching libhdf5 1.10's parsers (docs/reliability.md). Readable by HDF5 >= 1.8.
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), Handle::Kind::Plist);
  if (H5Pset_libver_bounds(fapl.id(), H5F_LIBVER_V18, H5F_LIBVER_V18) < 0) fail(path, ": cannot set the file format");
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.id());
  if (id < 0) fail(path, ": cannot create HDF5 file");
  return File(Handle(id, Handle::Kind::File), path);
}

void File::flush() { H5Fflush(handle_.id(), H5F_SCOPE_GLOBAL); }

Group Group::open(const Location& parent, const std::string& name) {
  hid_t id = H5Gopen2(parent.id(), name.c_str(), H5P_DEFAULT);
  if (id < 0) fail(parent.where(name), ": group missing");
  Group g(Handle(id, Handle::Kind::Group), parent.file(), parent.path() + "/" + name);
  check_group_header(g.loc());  // before any name is looked up in it
  return g;
}

Group Group::create(const Location& parent, const std::string& name) {
  hid_t id = H5Gcreate2(parent.id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) fail(parent.where(name), ": cannot create group");
  return Group(Handle(id, Handle::Kind::Group), parent.file(), parent.path() + "/" + name);
}

bool exists(const Location& loc, const std::string& name) {
  return H5Lexists(loc.id(), name.c_str(), H5P_DEFAULT) > 0;
}

std::vector<std::string> list(const Location& loc) {
  std::vector<std::string> names;
  auto cb = [](hid_t, const char* name, const H5L_info_t*, void* op) -> herr_t {
    static_cast<std::vector<std::string>*>(op)->emplace_back(name);
    return 0;
  };
  H5Literate(loc.id(), H5_INDEX_NAME, H5_ITER_INC, nullptr, cb, &names);
  return names;
}

namespace {

template <class T>
hid_t native_type() {
  if constexpr (std::is_same_v<T, float>) return H5T_NATIVE_FLOAT;
  else if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  else if constexpr (std::is_same_v<T, int64_t>) return H5T_NATIVE_INT64;
  else if constexpr (std::is_same_v<T, int32_t>) return H5T_NATIVE_INT32;
  else if constexpr (std::is_same_v<T, uint8_t>) return H5T_NATIVE_UINT8;
  else if constexpr (std::is_same_v<T, int8_t>) return H5T_NATIVE_INT8;
  else if constexpr (std::is_same_v<T, uint64_t>) return H5T_NATIVE_UINT64;
  else static_assert(sizeof(T) == 0, "unsupported HDF5 element type");
}

Handle open_dataset(const Location& loc, const std::string& name) {
  if (!exists(loc, name)) fail(loc.where(name), ": dataset missing");
  check_dataset_header(loc, name);
  hid_t id = H5Dopen2(loc.id(), name.c_str(), H5P_DEFAULT);
  if (id < 0) fail(loc.where(name), ": cannot open dataset");
  return Handle(id, Handle::Kind::Dataset);
}

Dims dataset_dims(const Location& loc, const std::string& name, hid_t ds) {
  Handle space(H5Dget_space(ds), Handle::Kind::Dataspace);
  int rank = H5Sget_simple_extent_ndims(space.id());
  if (rank < 0) fail(loc.where(name), ": cannot read dataspace");
  Dims dims(rank), max(rank);
  H5Sget_simple_extent_dims(space.id(), dims.data(), max.data());
  // A damaged dataspace message can declare more rows than its own maximum; libhdf5 1.10 accepts
  // it (newer versions refuse), and a reader would then walk millions of chunks that do not exist.
  for (int d = 0; d < rank; ++d)
    if (max[size_t(d)] != H5S_UNLIMITED && dims[size_t(d)] > max[size_t(d)])
      fail(loc.where(name), ": dimension ", d, " is ", dims[size_t(d)], ", more than its declared maximum ",
           max[size_t(d)], " (corrupt header?)");
  return dims;
}

size_t count(const Dims& dims) {
  size_t n = 1;
  for (auto d : dims) n *= d;
  return n;
}

// The element count of a dataset about to be read whole, refused when its declared shape would not
// fit in memory: a corrupt or hostile header must give an error naming the dataset, not bad_alloc.
size_t checked_count(const Location& loc, const std::string& name, const Dims& dims, double bytes_per_element) {
  double n = 1;
  for (auto d : dims) n *= double(d);
  const double bytes = n * bytes_per_element, limit = physical_memory_bytes();
  if (bytes > limit)
    fail(loc.where(name), ": declares shape ", dims_text(dims), " (", bytes / 1e9, " GB), more than this machine's ",
         limit / 1e9, " GB of memory (corrupt header?)");
  return size_t(n);
}

// Checks that the stored element class is compatible with T (floats into floats, integers into integers).
template <class T>
void check_class(const Location& loc, const std::string& name, hid_t ds) {
  Handle type(H5Dget_type(ds), Handle::Kind::Datatype);
  H5T_class_t cls = H5Tget_class(type.id());
  const bool want_float = std::is_floating_point_v<T>;
  if (want_float && cls != H5T_FLOAT) fail(loc.where(name), ": expected floating-point data, found ", dtype_name(loc, name));
  if (!want_float && cls != H5T_INTEGER) fail(loc.where(name), ": expected integer data, found ", dtype_name(loc, name));
  // A damaged datatype message can declare numbers of gigabytes; HDF5 would size its conversion
  // buffer by it (the anchors fuzzer's 4 GB allocations of 2026-12-24).
  const size_t size = H5Tget_size(type.id());
  if (size != 1 && size != 2 && size != 4 && size != 8)
    fail(loc.where(name), ": elements of ", size, " bytes (numbers are 1, 2, 4 or 8; corrupt header?)");
}

}  // namespace

template <class T>
void write(const Location& loc, const std::string& name, const T* data, const Dims& dims, const WriteOptions& opt) {
  Handle space(H5Screate_simple(int(dims.size()), dims.data(), nullptr), Handle::Kind::Dataspace);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), Handle::Kind::Plist);
  if (opt.chunk_rows > 0 && !dims.empty() && dims[0] > 0) {
    Dims chunk = dims;
    chunk[0] = std::min<hsize_t>(opt.chunk_rows, dims[0]);
    H5Pset_chunk(dcpl.id(), int(chunk.size()), chunk.data());
    if (opt.shuffle) H5Pset_shuffle(dcpl.id());
    if (opt.deflate > 0) H5Pset_deflate(dcpl.id(), unsigned(opt.deflate));
  }
  hid_t id = H5Dcreate2(loc.id(), name.c_str(), native_type<T>(), space.id(), H5P_DEFAULT, dcpl.id(), H5P_DEFAULT);
  if (id < 0) fail(loc.where(name), ": cannot create dataset");
  Handle ds(id, Handle::Kind::Dataset);
  if (count(dims) > 0 && H5Dwrite(ds.id(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail(loc.where(name), ": write failed");
}

void write_strings(const Location& loc, const std::string& name, const std::vector<std::string>& values) {
  // Fixed-length, null-padded UTF-8: variable-length strings live in HDF5's global heap, whose reader
  // segfaults on a corrupt file (issue 20); a fixed-width dataset is plain bytes like any other.
  size_t width = 1;
  for (const auto& v : values) width = std::max(width, v.size());
  Handle type(H5Tcopy(H5T_C_S1), Handle::Kind::Datatype);
  H5Tset_size(type.id(), width);
  H5Tset_strpad(type.id(), H5T_STR_NULLPAD);
  H5Tset_cset(type.id(), H5T_CSET_UTF8);
  Dims dims{values.size()};
  Handle space(H5Screate_simple(1, dims.data(), nullptr), Handle::Kind::Dataspace);
  hid_t id = H5Dcreate2(loc.id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) fail(loc.where(name), ": cannot create string dataset");
  Handle ds(id, Handle::Kind::Dataset);
  std::vector<char> buf(values.size() * width, '\0');
  for (size_t i = 0; i < values.size(); ++i) std::memcpy(buf.data() + i * width, values[i].data(), values[i].size());
  if (!values.empty() && H5Dwrite(ds.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
    fail(loc.where(name), ": write failed");
}

std::string dims_text(const Dims& d) {
  std::string s = "[";
  for (size_t i = 0; i < d.size(); ++i) s += (i ? ", " : "") + std::to_string(d[i]);
  return s + "]";
}

void expect_shape(const Location& loc, const std::string& name, const Dims& expected) {
  const Dims got = shape(loc, name);
  if (got != expected) fail(loc.where(name), ": has shape ", dims_text(got), ", expected ", dims_text(expected));
}

Dims shape(const Location& loc, const std::string& name) {
  Handle ds = open_dataset(loc, name);
  return dataset_dims(loc, name, ds.id());
}

std::string dtype_name(const Location& loc, const std::string& name) {
  Handle ds = open_dataset(loc, name);
  Handle type(H5Dget_type(ds.id()), Handle::Kind::Datatype);
  const size_t bytes = H5Tget_size(type.id());
  switch (H5Tget_class(type.id())) {
    case H5T_FLOAT: return cat("float", bytes * 8);
    case H5T_INTEGER: return cat(H5Tget_sign(type.id()) == H5T_SGN_NONE ? "uint" : "int", bytes * 8);
    case H5T_STRING: return "string";
    default: return "other";
  }
}

template <class T>
std::vector<T> read(const Location& loc, const std::string& name, Dims* dims_out) {
  Handle ds = open_dataset(loc, name);
  check_class<T>(loc, name, ds.id());
  Dims dims = dataset_dims(loc, name, ds.id());
  std::vector<T> out(checked_count(loc, name, dims, sizeof(T)));
  if (!out.empty() && !dims.empty()) {
    read_rows_guarded(ds.id(), native_type<T>(), dims, 0, dims[0], out.data(), loc.where(name));
  } else if (!out.empty()) {  // a scalar
    check_compact_storage(ds.id(), loc.where(name));
    if (H5Dread(ds.id(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      fail(loc.where(name), ": read failed (corrupt or truncated data)");
  }
  if (dims_out) *dims_out = dims;
  return out;
}

std::vector<std::string> read_strings(const Location& loc, const std::string& name) {
  Handle ds = open_dataset(loc, name);
  Handle ftype(H5Dget_type(ds.id()), Handle::Kind::Datatype);
  if (H5Tget_class(ftype.id()) != H5T_STRING) fail(loc.where(name), ": expected strings, found ", dtype_name(loc, name));
  Dims dims = dataset_dims(loc, name, ds.id());
  const bool variable = H5Tis_variable_str(ftype.id()) > 0;
  const size_t width = variable ? 0 : H5Tget_size(ftype.id());
  // Our strings are ids and names; a wider fixed width is a damaged datatype (the checkpoint
  // fuzzer's 21 GB of parameter names).
  constexpr size_t kMaxWidth = size_t(1) << 20;
  if (width > kMaxWidth) fail(loc.where(name), ": strings of ", width, " bytes each (more than 1 MiB; corrupt header?)");
  // Each string costs its std::string, its pointer and (fixed width) its bytes twice, in the read
  // buffer and in the string, before any is filled.
  const size_t n = checked_count(loc, name, dims, double(sizeof(std::string) + sizeof(char*) + 2 * width));
  std::vector<std::string> out(n);
  if (n == 0) return out;
  if (variable) {
    Handle mtype(H5Tcopy(H5T_C_S1), Handle::Kind::Datatype);
    H5Tset_size(mtype.id(), H5T_VARIABLE);
    H5Tset_cset(mtype.id(), H5Tget_cset(ftype.id()));
    std::vector<char*> ptrs(n, nullptr);
    const bool ok = H5Dread(ds.id(), mtype.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) >= 0;
    if (ok)
      for (size_t i = 0; i < n; ++i) out[i] = ptrs[i] ? ptrs[i] : "";
    // Reclaimed on failure too: a read that fails half-way has allocated the strings before it.
    Handle space(H5Dget_space(ds.id()), Handle::Kind::Dataspace);
    H5Dvlen_reclaim(mtype.id(), space.id(), H5P_DEFAULT, ptrs.data());
    if (!ok) fail(loc.where(name), ": read failed (corrupt or truncated data)");
  } else {
    std::vector<char> buf(n * width);
    if (!dims.empty()) {
      read_rows_guarded(ds.id(), ftype.id(), dims, 0, dims[0], buf.data(), loc.where(name));
    } else {  // a scalar
      check_compact_storage(ds.id(), loc.where(name));
      if (H5Dread(ds.id(), ftype.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0) fail(loc.where(name), ": read failed");
    }
    for (size_t i = 0; i < n; ++i) out[i] = std::string(buf.data() + i * width, strnlen(buf.data() + i * width, width));
  }
  return out;
}

template <class T>
void read_rows(const Location& loc, const std::string& name, hsize_t row0, hsize_t nrows, T* out) {
  Handle ds = open_dataset(loc, name);
  check_class<T>(loc, name, ds.id());
  Dims dims = dataset_dims(loc, name, ds.id());
  if (dims.empty()) fail(loc.where(name), ": a scalar has no rows");
  read_rows_guarded(ds.id(), native_type<T>(), dims, row0, nrows, out, loc.where(name));
}

namespace {
Handle open_or_replace_attr(const Location& loc, const std::string& key, hid_t type, hid_t space) {
  if (H5Aexists(loc.id(), key.c_str()) > 0) H5Adelete(loc.id(), key.c_str());
  hid_t id = H5Acreate2(loc.id(), key.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) fail(loc.where("@" + key), ": cannot create attribute");
  return Handle(id, Handle::Kind::Attribute);
}
Handle open_attr(const Location& loc, const std::string& key) {
  if (!has_attr(loc, key)) fail(loc.where("@" + key), ": attribute missing");
  return Handle(H5Aopen(loc.id(), key.c_str(), H5P_DEFAULT), Handle::Kind::Attribute);
}
}  // namespace

void set_attr(const Location& loc, const std::string& key, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), Handle::Kind::Datatype);
  H5Tset_size(type.id(), value.size() + 1);
  H5Tset_cset(type.id(), H5T_CSET_UTF8);
  Handle space(H5Screate(H5S_SCALAR), Handle::Kind::Dataspace);
  Handle attr = open_or_replace_attr(loc, key, type.id(), space.id());
  H5Awrite(attr.id(), type.id(), value.c_str());
}

void set_attr(const Location& loc, const std::string& key, int64_t value) {
  Handle space(H5Screate(H5S_SCALAR), Handle::Kind::Dataspace);
  Handle attr = open_or_replace_attr(loc, key, H5T_NATIVE_INT64, space.id());
  H5Awrite(attr.id(), H5T_NATIVE_INT64, &value);
}

void set_attr(const Location& loc, const std::string& key, double value) {
  Handle space(H5Screate(H5S_SCALAR), Handle::Kind::Dataspace);
  Handle attr = open_or_replace_attr(loc, key, H5T_NATIVE_DOUBLE, space.id());
  H5Awrite(attr.id(), H5T_NATIVE_DOUBLE, &value);
}

bool has_attr(const Location& loc, const std::string& key) {
  check_object_header(loc);
  const htri_t r = H5Aexists(loc.id(), key.c_str());
  if (r < 0) fail(loc.where("@" + key), ": cannot read the object header (damaged file?)");
  return r > 0;
}

std::string attr_string(const Location& loc, const std::string& key) {
  Handle attr = open_attr(loc, key);
  Handle ftype(H5Aget_type(attr.id()), Handle::Kind::Datatype);
  if (H5Tget_class(ftype.id()) != H5T_STRING) fail(loc.where("@" + key), ": attribute is not a string");
  if (H5Tis_variable_str(ftype.id()) > 0) {
    char* ptr = nullptr;
    Handle mtype(H5Tcopy(H5T_C_S1), Handle::Kind::Datatype);
    H5Tset_size(mtype.id(), H5T_VARIABLE);
    H5Tset_cset(mtype.id(), H5Tget_cset(ftype.id()));
    if (H5Aread(attr.id(), mtype.id(), &ptr) < 0) fail(loc.where("@" + key), ": cannot read string attribute");
    std::string out = ptr ? ptr : "";
    H5free_memory(ptr);
    return out;
  }
  std::vector<char> buf(H5Tget_size(ftype.id()) + 1, '\0');
  H5Aread(attr.id(), ftype.id(), buf.data());
  return std::string(buf.data());
}

int64_t attr_int(const Location& loc, const std::string& key) {
  Handle attr = open_attr(loc, key);
  int64_t v = 0;
  if (H5Aread(attr.id(), H5T_NATIVE_INT64, &v) < 0) fail(loc.where("@" + key), ": attribute is not an integer");
  return v;
}

double attr_double(const Location& loc, const std::string& key) {
  Handle attr = open_attr(loc, key);
  double v = 0;
  if (H5Aread(attr.id(), H5T_NATIVE_DOUBLE, &v) < 0) fail(loc.where("@" + key), ": attribute is not a number");
  return v;
}

#define TDDM_H5_INSTANTIATE(T)                                                                      \
  template void write<T>(const Location&, const std::string&, const T*, const Dims&, const WriteOptions&); \
  template std::vector<T> read<T>(const Location&, const std::string&, Dims*);                     \
  template void read_rows<T>(const Location&, const std::string&, hsize_t, hsize_t, T*);
TDDM_H5_INSTANTIATE(float)
TDDM_H5_INSTANTIATE(double)
TDDM_H5_INSTANTIATE(int64_t)
TDDM_H5_INSTANTIATE(int32_t)
TDDM_H5_INSTANTIATE(uint8_t)
TDDM_H5_INSTANTIATE(int8_t)
TDDM_H5_INSTANTIATE(uint64_t)
#undef TDDM_H5_INSTANTIATE

}  // namespace tddm::h5
