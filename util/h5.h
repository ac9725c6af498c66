// Thin RAII helpers over the HDF5 C API. Every failure throws tddm::Error naming the file and the
// object ("scenes.h5: dataset 'lanes': ..."), and HDF5's own stderr dump is switched off.
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace tddm::h5 {

// Owns one hid_t and closes it with the right H5*close.
class Handle {
 public:
  enum class Kind { File, Group, Dataset, Dataspace, Datatype, Attribute, Plist };
  Handle() = default;
  Handle(hid_t id, Kind kind) : id_(id), kind_(kind) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_), kind_(o.kind_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept;
  ~Handle() { close(); }
  hid_t id() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void close();

 private:
  hid_t id_ = -1;
  Kind kind_ = Kind::File;
};

using Dims = std::vector<hsize_t>;

// A file or group location, carrying the file path for error messages.
class Location {
 public:
  Location(hid_t id, std::string file, std::string path) : id_(id), file_(std::move(file)), path_(std::move(path)) {}
  hid_t id() const { return id_; }
  const std::string& file() const { return file_; }
  // "/a/b" path of this location inside the file, for messages.
  const std::string& path() const { return path_; }
  std::string where(const std::string& name) const;

 private:
  hid_t id_;
  std::string file_;
  std::string path_;
};

class Group;

// In-memory files: after register_file_image(path, bytes), File::open_read(path) reads those bytes
// through HDF5's core driver instead of the file system (every reader of scenes, scenarios, anchors
// and checkpoints opens through it). The fuzzers feed their inputs this way; nothing else registers.
void register_file_image(const std::string& path, std::vector<uint8_t> bytes);
void unregister_file_image(const std::string& path);
// Bytes [offset, offset + n) of the file at path (its registered image, if any); false past its end.
bool read_file_bytes(const std::string& path, uint64_t offset, void* dst, size_t n);

class File {
 public:
  // Opens read-only; throws naming the path if it is missing or not HDF5.
  static File open_read(const std::string& path);
  // Creates (truncating) for writing.
  static File create(const std::string& path);
  Location root() const { return Location(handle_.id(), path_, ""); }
  const std::string& path() const { return path_; }
  hid_t id() const { return handle_.id(); }
  void flush();

 private:
  File(Handle h, std::string path) : handle_(std::move(h)), path_(std::move(path)) {}
  Handle handle_;
  std::string path_;
};

class Group {
 public:
  static Group open(const Location& parent, const std::string& name);
  static Group create(const Location& parent, const std::string& name);
  Location loc() const { return Location(handle_.id(), file_, path_); }

 private:
  Group(Handle h, std::string file, std::string path) : handle_(std::move(h)), file_(std::move(file)), path_(std::move(path)) {}
  Handle handle_;
  std::string file_;
  std::string path_;
};

bool exists(const Location& loc, const std::string& name);
std::vector<std::string> list(const Location& loc);

// Storage options for new datasets: chunking along axis 0 and deflate level (0 = none).
struct WriteOptions {
  hsize_t chunk_rows = 0;  // 0: contiguous
  int deflate = 0;
  bool shuffle = true;
};

template <class T>
void write(const Location& loc, const std::string& name, const T* data, const Dims& dims, const WriteOptions& opt = {});
template <class T>
void write(const Location& loc, const std::string& name, const std::vector<T>& data, const Dims& dims,
           const WriteOptions& opt = {}) {
  write(loc, name, data.data(), dims, opt);
}
void write_strings(const Location& loc, const std::string& name, const std::vector<std::string>& values);

// Shape of a dataset; throws naming it if absent.
Dims shape(const Location& loc, const std::string& name);
// "[a, b, c]": a shape as errors print it.
std::string dims_text(const Dims& d);
// Refuses dataset `name` unless its shape is `expected` (checked before a whole read, so that a
// damaged header's count is an error, not an allocation): "...: 'name' has shape [a, b], expected [c]".
void expect_shape(const Location& loc, const std::string& name, const Dims& expected);
// The dataset's element class as text ("float32", "int64", "uint8", "string", ...).
std::string dtype_name(const Location& loc, const std::string& name);

// Reads a whole dataset, converting to T; checks the stored class matches (float vs integer).
template <class T>
std::vector<T> read(const Location& loc, const std::string& name, Dims* dims_out = nullptr);
// Strings: written fixed-length (null-padded UTF-8); read fixed- or variable-length (files of earlier
// versions and of other tools).
std::vector<std::string> read_strings(const Location& loc, const std::string& name);

// Reads rows [row0, row0 + nrows) along axis 0 into out (which must hold nrows * row size).
template <class T>
void read_rows(const Location& loc, const std::string& name, hsize_t row0, hsize_t nrows, T* out);

// Attributes on a location (or on a named child object when object is non-empty).
void set_attr(const Location& loc, const std::string& key, const std::string& value);
void set_attr(const Location& loc, const std::string& key, int64_t value);
void set_attr(const Location& loc, const std::string& key, double value);
bool has_attr(const Location& loc, const std::string& key);
std::string attr_string(const Location& loc, const std::string& key);
int64_t attr_int(const Location& loc, const std::string& key);
double attr_double(const Location& loc, const std::string& key);

// Switches off HDF5's automatic error printing on the calling thread (HDF5 keeps it per thread): File::open_read/
// create, scenario and chunk reads and the chunk writer call it, so no thread prints HDF5's own stack.
void silence_errors();

}  // namespace tddm::h5
