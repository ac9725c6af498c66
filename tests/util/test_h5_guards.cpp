// Guards against libhdf5 1.10.8's parsers on damaged files: chunked datasets read through our own
// chunk decoder (util/h5_chunks.h), the checksummed format File::create writes, and version-1
// attribute messages checked before HDF5 parses them (util/h5_headers.h).
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "tests/error_of.h"
#include "util/h5.h"
#include "util/h5_chunks.h"

using namespace tddm;
using tddm::test::error_of;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("tddm_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

std::vector<float> ramp(size_t n) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = float(i) * 0.25f - 7.0f;
  return v;
}

// The file offset and size of the stored chunk holding row `row` of dataset `name`.
std::pair<haddr_t, hsize_t> chunk_bytes_of(const std::string& path, const char* name, hsize_t row, int ndims) {
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
  std::vector<hsize_t> offset(size_t(ndims), 0);
  offset[0] = row;
  unsigned mask = 0;
  haddr_t addr = 0;
  hsize_t size = 0;
  EXPECT_GE(H5Dget_chunk_info_by_coord(ds, offset.data(), &mask, &addr, &size), 0);
  H5Dclose(ds), H5Fclose(f);
  return {addr, size};
}

void overwrite(const std::string& path, uint64_t at, const std::string& bytes) {
  std::fstream io(path, std::ios::in | std::ios::out | std::ios::binary);
  io.seekp(std::streamoff(at));
  io.write(bytes.data(), std::streamsize(bytes.size()));
}

class H5Chunks : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = temp_path("h5chunks.h5");
    h5::File f = h5::File::create(path_);
    // 100 rows of [3, 2] floats in chunks of 7 rows: the last chunk is partial.
    h5::write(f.root(), "deflated", values_, {100, 3, 2}, h5::WriteOptions{7, 1, true});
    h5::write(f.root(), "unfiltered", values_, {100, 3, 2}, h5::WriteOptions{7, 0, false});
    h5::write(f.root(), "contiguous", values_, {100, 3, 2});
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
  std::vector<float> values_ = ramp(600);
};

TEST_F(H5Chunks, LayoutSaysWhatOurDecoderCanRead) {
  h5::File f = h5::File::open_read(path_);
  auto layout = [&](const char* name, hid_t type) {
    h5::Handle ds(H5Dopen2(f.id(), name, H5P_DEFAULT), h5::Handle::Kind::Dataset);
    return h5::chunk_layout(ds.id(), type, h5::shape(f.root(), name));
  };
  const h5::ChunkLayout d = layout("deflated", H5T_NATIVE_FLOAT);
  EXPECT_TRUE(d.decodable);
  EXPECT_EQ(d.chunk_rows, 7u);
  EXPECT_EQ(d.row_bytes, 6 * sizeof(float));
  ASSERT_EQ(d.filters.size(), 2u);
  EXPECT_EQ(d.filters[0], h5::Filter::Shuffle);
  EXPECT_EQ(d.filters[1], h5::Filter::Deflate);
  EXPECT_TRUE(layout("unfiltered", H5T_NATIVE_FLOAT).decodable);
  EXPECT_FALSE(layout("contiguous", H5T_NATIVE_FLOAT).decodable);
  EXPECT_FALSE(layout("deflated", H5T_NATIVE_DOUBLE).decodable);  // a conversion: HDF5's path
}

TEST_F(H5Chunks, GuardedReadsEqualHdf5sAcrossChunkBoundaries) {
  h5::File f = h5::File::open_read(path_);
  for (const char* name : {"deflated", "unfiltered", "contiguous"}) {
    EXPECT_EQ(h5::read<float>(f.root(), name), values_) << name;
    for (auto [row0, n] : {std::pair<hsize_t, hsize_t>{0, 100}, {6, 2}, {7, 7}, {13, 30}, {99, 1}, {98, 0}}) {
      std::vector<float> got(n * 6, -1.f);
      h5::read_rows(f.root(), name, row0, n, got.data());
      EXPECT_EQ(got, std::vector<float>(values_.begin() + std::ptrdiff_t(row0 * 6),
                                        values_.begin() + std::ptrdiff_t((row0 + n) * 6)))
          << name << " rows " << row0 << " + " << n;
    }
  }
  std::vector<float> out(6);
  EXPECT_NE(error_of([&] { h5::read_rows(f.root(), "deflated", 100, 1, out.data()); }).find("out of range"),
            std::string::npos);
}

TEST_F(H5Chunks, ADamagedDeflateChunkIsAOneLineErrorNamingItsRows) {
  const auto [addr, size] = chunk_bytes_of(path_, "deflated", 7, 3);
  overwrite(path_, addr + size / 3, std::string(16, '\x5a'));
  h5::File f = h5::File::open_read(path_);
  std::vector<float> out(7 * 6);
  EXPECT_NO_THROW(h5::read_rows(f.root(), "deflated", 0, 7, out.data()));  // chunk 0 is intact
  const std::string err = error_of([&] { h5::read_rows(f.root(), "deflated", 7, 7, out.data()); });
  EXPECT_NE(err.find("'deflated': chunk of rows [7, 14)"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  EXPECT_FALSE(error_of([&] { h5::read<float>(f.root(), "deflated"); }).empty());
}

TEST_F(H5Chunks, AnImpossibleStoredSizeIsRefusedBeforeAnyAllocation) {
  {  // rows of 64 incompressible floats: a chunk of 7 rows stores more than 1.5 kB
    h5::File f = h5::File::create(path_);
    std::vector<float> noise(100 * 64);
    uint32_t x = 12345;
    for (float& v : noise) v = float(x = x * 1664525u + 1013904223u);
    h5::write(f.root(), "noise", noise, {100, 64}, h5::WriteOptions{7, 1, true});
  }
  h5::File f = h5::File::open_read(path_);
  h5::Handle ds(H5Dopen2(f.id(), "noise", H5P_DEFAULT), h5::Handle::Kind::Dataset);
  h5::ChunkLayout l = h5::chunk_layout(ds.id(), H5T_NATIVE_FLOAT, {100, 64});
  std::vector<uint8_t> out, scratch;
  EXPECT_NO_THROW(h5::decode_chunk(ds.id(), l, {100, 64}, 0, out, scratch, "probe"));
  l.row_bytes = 1;  // as if the header promised rows far smaller than what is stored
  const std::string err = error_of([&] { h5::decode_chunk(ds.id(), l, {100, 64}, 0, out, scratch, "probe"); });
  EXPECT_NE(err.find("probe: chunk of rows [0, 7): stored size"), std::string::npos) << err;
  EXPECT_NE(err.find("impossible"), std::string::npos) << err;
  l.row_bytes = size_t(1) << 30;  // as if the header declared chunks of 7 GiB
  EXPECT_NE(error_of([&] { h5::decode_chunk(ds.id(), l, {100, 64}, 0, out, scratch, "probe"); }).find("more than 1 GiB"),
            std::string::npos);
}

// A chunk stored shorter than its rows, in a dataset HDF5 must convert (doubles read as floats):
// libhdf5 1.10.8 trusts the chunk index and copies past its buffer (the fuzzer's scenes finding of
// 2026-12-24); the chunks are now decoded and size-checked here before HDF5 converts them.
TEST_F(H5Chunks, AShortChunkOfAConvertedDatasetIsAnErrorNotAnOverread) {
  {  // HDF5's default format: its version-1 B-tree stores each chunk's size, unfiltered ones too
    hid_t f = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[2] = {20, 6}, chunk[2] = {5, 6};
    hid_t space = H5Screate_simple(2, dims, nullptr), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    hid_t ds = H5Dcreate2(f, "doubles", H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    std::vector<double> rows(20 * 6);
    for (size_t i = 0; i < rows.size(); ++i) rows[i] = double(i) * 0.5;
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data());
    const hsize_t second[2] = {5, 0};
    ASSERT_GE(H5Dwrite_chunk(ds, H5P_DEFAULT, 0, second, 5 * 6 * sizeof(double) / 2, rows.data()), 0);  // half a chunk
    H5Dclose(ds), H5Pclose(dcpl), H5Sclose(space), H5Fclose(f);
  }
  h5::File f = h5::File::open_read(path_);
  h5::Handle ds(H5Dopen2(f.id(), "doubles", H5P_DEFAULT), h5::Handle::Kind::Dataset);
  const h5::ChunkLayout l = h5::chunk_layout(ds.id(), H5T_NATIVE_FLOAT, {20, 6});
  EXPECT_FALSE(l.decodable);
  EXPECT_TRUE(l.verifiable);
  EXPECT_EQ(l.file_row_bytes, 6 * sizeof(double));
  std::vector<float> out(5 * 6);
  h5::read_rows(f.root(), "doubles", 0, 5, out.data());  // chunk 0 is whole, and converted
  EXPECT_EQ(out[7], 3.5f);
  const std::string err = error_of([&] { h5::read_rows(f.root(), "doubles", 5, 5, out.data()); });
  EXPECT_NE(err.find("'doubles': chunk of rows [5, 10)"), std::string::npos) << err;
  EXPECT_NE(err.find("expected 240"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
}

// The fuzzer's scenes timeout of 2026-12-24: a dataspace declaring 16 M rows against a maximum of 1
// (libhdf5 1.10.8 accepts it) had the reader walk 16 M chunks that do not exist.
TEST_F(H5Chunks, RowsBeyondTheDeclaredMaximumAreRefused) {
  const hsize_t rows = 12345;
  {  // HDF5's default format: no checksum over the dataspace message, so it can be damaged in place
    hid_t f = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t space = H5Screate_simple(1, &rows, &rows);
    hid_t ds = H5Dcreate2(f, "rows", H5T_NATIVE_FLOAT, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dclose(ds), H5Sclose(space), H5Fclose(f);
  }
  std::ifstream in(path_, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  std::string both(16, '\0');
  for (int i = 0; i < 8; ++i) both[size_t(i)] = both[size_t(8 + i)] = char((rows >> (8 * i)) & 0xff);
  const size_t at = bytes.find(both);  // the dataspace message: current size, then maximum
  ASSERT_NE(at, std::string::npos);
  overwrite(path_, at, std::string("\x00\x00\x01\x00\x00\x00\x00\x00", 8));  // 65536 rows
  h5::File f = h5::File::open_read(path_);
  const std::string err = error_of([&] { h5::shape(f.root(), "rows"); });
  EXPECT_NE(err.find("'rows': dimension 0 is 65536, more than its declared maximum 12345"), std::string::npos) << err;
}

// Compact datasets hold their data in the object header; a damaged one declaring no bytes made
// libhdf5 copy from a null buffer (tests/fuzz/regressions/scenes/compact-data-of-no-bytes.h5).
// Whole ones read as before, rows and scalars.
TEST_F(H5Chunks, CompactDatasetsReadAndTheirStoredSizeIsChecked) {
  {
    hid_t f = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_layout(dcpl, H5D_COMPACT);
    const hsize_t dims[2] = {4, 3};
    hid_t space = H5Screate_simple(2, dims, nullptr), scalar = H5Screate(H5S_SCALAR);
    hid_t rows = H5Dcreate2(f, "rows", H5T_NATIVE_FLOAT, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    hid_t one = H5Dcreate2(f, "one", H5T_NATIVE_DOUBLE, scalar, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    const std::vector<float> v = ramp(12);
    const double x = 2.5;
    H5Dwrite(rows, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dwrite(one, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &x);
    H5Dclose(rows), H5Dclose(one), H5Sclose(space), H5Sclose(scalar), H5Pclose(dcpl), H5Fclose(f);
  }
  h5::File f = h5::File::open_read(path_);
  EXPECT_EQ(h5::read<float>(f.root(), "rows"), ramp(12));
  EXPECT_EQ(h5::read<double>(f.root(), "one"), std::vector<double>{2.5});
  h5::Handle ds(H5Dopen2(f.id(), "rows", H5P_DEFAULT), h5::Handle::Kind::Dataset);
  EXPECT_NO_THROW(h5::check_compact_storage(ds.id(), "probe"));
}

// The scenarios fuzzer's SIGFPE of 2026-12-24: a layout message declaring a chunk dimension of 0
// made libhdf5 1.10.8 divide by it inside H5Dopen2 (H5D__chunk_set_info).
TEST_F(H5Chunks, AChunkDimensionOfZeroIsRefusedBeforeHdf5OpensTheDataset) {
  {  // HDF5's default format: a version-1 object header with a version-3 layout message
    hid_t f = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[2] = {100, 6}, chunk[2] = {7, 6};
    hid_t space = H5Screate_simple(2, dims, nullptr), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    hid_t ds = H5Dcreate2(f, "rows", H5T_NATIVE_FLOAT, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Dclose(ds), H5Pclose(dcpl), H5Sclose(space), H5Fclose(f);
  }
  {
    h5::File f = h5::File::open_read(path_);
    EXPECT_EQ(h5::shape(f.root(), "rows"), (h5::Dims{100, 6}));  // the walk accepts a whole layout
  }
  std::ifstream in(path_, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::string dims("\x07\x00\x00\x00\x06\x00\x00\x00\x04\x00\x00\x00", 12);  // chunk 7 x 6 of 4-byte floats
  const size_t at = bytes.find(dims);
  ASSERT_NE(at, std::string::npos);
  ASSERT_EQ(bytes.find(dims, at + 1), std::string::npos);
  overwrite(path_, at, std::string(1, '\0'));
  h5::File f = h5::File::open_read(path_);
  const std::string err = error_of([&] { h5::shape(f.root(), "rows"); });
  EXPECT_NE(err.find("'rows': damaged data layout message at byte"), std::string::npos) << err;
  EXPECT_NE(err.find("chunk dimension 0 is 0"), std::string::npos) << err;
}

// The checkpoint fuzzer's 23 GB inputs of 2026-12-24: an old-style group's local heap whose free
// list runs in a cycle made libhdf5 1.10.8 allocate a list node per step of H5Lexists' lookup until
// the allocation failed (tens of GB, a minute). The root group's heap is walked when the file opens.
TEST_F(H5Chunks, ACyclicLocalHeapFreeListIsRefusedWhenTheFileOpens) {
  {  // HDF5's default format: the root group is a symbol table with a local heap of dataset names
    hid_t f = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[1] = {4};
    hid_t space = H5Screate_simple(1, dims, nullptr);
    hid_t ds = H5Dcreate2(f, "values", H5T_NATIVE_FLOAT, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dclose(ds), H5Sclose(space), H5Fclose(f);
  }
  {
    h5::File f = h5::File::open_read(path_);
    EXPECT_EQ(h5::shape(f.root(), "values"), (h5::Dims{4}));  // the walk accepts a whole heap
  }
  std::ifstream in(path_, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const size_t heap = bytes.find("HEAP");
  ASSERT_NE(heap, std::string::npos);
  auto u64 = [&](size_t at) { uint64_t v; std::memcpy(&v, bytes.data() + at, 8); return v; };
  const uint64_t size = u64(heap + 8), data = u64(heap + 24);
  ASSERT_GE(size, 48u);
  // The free list's head at offset 32 of the data segment, whose block names itself as the next one.
  const uint64_t block = 32, next = 32, block_size = 16;
  std::string head(8, '\0'), pair(16, '\0');
  std::memcpy(head.data(), &block, 8);
  std::memcpy(pair.data(), &next, 8), std::memcpy(pair.data() + 8, &block_size, 8);
  overwrite(path_, heap + 16, head);
  overwrite(path_, data + block, pair);
  const std::string err = error_of([&] { h5::File::open_read(path_); });
  EXPECT_NE(err.find("damaged group (the free list of its local heap runs in a cycle)"), std::string::npos) << err;
  EXPECT_NE(err.find(path_), std::string::npos) << err;
}

TEST_F(H5Chunks, FilesWeWriteCarryHeaderChecksums) {
  // Superblock version 2 or 3 (HDF5 1.8's format) has a checksum, and so do its object headers.
  std::ifstream in(path_, std::ios::binary);
  std::vector<char> head(9);
  in.read(head.data(), 9);
  ASSERT_EQ(std::string(head.data() + 1, 3), "HDF");
  EXPECT_GE(int(head[8]), 2) << "superblock version";
}

TEST_F(H5Chunks, ADamagedAttributeHeaderIsRefusedNotParsed) {
  {
    h5::File f = h5::File::create(path_);
    h5::set_attr(f.root(), "probe_attribute_name", std::string("value"));
  }
  std::ifstream in(path_, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t at = bytes.find("probe_attribute_name");
  ASSERT_NE(at, std::string::npos);
  overwrite(path_, at + 3, "Q");  // one byte of the attribute's name, inside the object header
  const std::string err = error_of([&] {
    h5::File f = h5::File::open_read(path_);
    h5::attr_string(f.root(), "probe_attribute_name");
  });
  EXPECT_NE(err.find(path_), std::string::npos) << err;
  EXPECT_NE(err.find("damaged"), std::string::npos) << err;  // the checksum, not a missing name
}

TEST(H5Headers, AnAttributeWhoseDataOverrunsItsMessageIsRefused) {
  // HDF5's default ("earliest") format, as h5py and older tools write it: no header checksums.
  const std::string path = temp_path("v1attr.h5");
  {
    hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(f, "num_samples", H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    const int64_t v = 42;
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a), H5Sclose(space), H5Fclose(f);
  }
  {
    h5::File f = h5::File::open_read(path);
    EXPECT_EQ(h5::attr_int(f.root(), "num_samples"), 42);  // the check passes intact headers
  }
  // Version-1 attribute message: 8 bytes, the name padded to 8 ("num_samples\0" -> 16), then the
  // datatype, whose bytes 4-7 are its size: 8 -> 40, as in tests/fuzz/regressions/anchors.
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t name = bytes.find("num_samples");
  ASSERT_NE(name, std::string::npos);
  ASSERT_EQ(bytes[name + 16 + 4], '\x08');
  overwrite(path, name + 16 + 4, "\x28");
  const std::string err = error_of([&] {
    h5::File f = h5::File::open_read(path);
    h5::attr_int(f.root(), "num_samples");
  });
  EXPECT_NE(err.find(path + ": damaged attribute message"), std::string::npos) << err;
  EXPECT_NE(err.find("1 values of 40 bytes in 8 bytes of data"), std::string::npos) << err;
  std::filesystem::remove(path);
}

}  // namespace
