// Attribute messages of version-1 object headers, checked before HDF5 parses them. Files in HDF5
// 1.8's format (what File::create writes) have version-2 headers with checksums, which HDF5
// verifies itself; version-1 headers (HDF5's default "earliest" format, h5py's too) have none, and
// libhdf5 1.10.8 reads past an attribute message whose declared name, datatype or dataspace sizes
// exceed the message, and divides by a chunk dimension of 0 when it opens a dataset whose layout
// message declares one (docs/reliability.md). Layouts: HDF5 File Format Specification, sections
// IV.A.1.a (version-1 object header), IV.A.2.i (data layout message) and IV.A.2.m (attribute message).
#include "util/h5_headers.h"

#include <cstring>
#include <optional>

#include "util/error.h"

namespace tddm::h5 {

namespace {

constexpr uint16_t kContinuation = 0x10, kAttribute = 0x0C, kLayout = 0x08, kSymbolTable = 0x11;
constexpr uint64_t kMaxHeaderBytes = uint64_t(64) << 20;

uint64_t little_endian(const uint8_t* p, size_t n) {
  uint64_t v = 0;
  for (size_t i = 0; i < n; ++i) v |= uint64_t(p[i]) << (8 * i);
  return v;
}

size_t pad8(size_t n) { return (n + 7) / 8 * 8; }

// Sizes of file offsets and lengths, from the superblock at the file's start; none when the file
// does not start with one (addresses are relative to the superblock, and we do not look past a
// user block in front of it).
struct Sizes {
  size_t offsets = 8, lengths = 8;
};

std::optional<Sizes> superblock_sizes(const std::string& path, const std::string& where) {
  uint8_t sb[16];
  if (!read_file_bytes(path, 0, sb, sizeof(sb)) || std::memcmp(sb, "\x89HDF\r\n\x1a\n", 8) != 0) return std::nullopt;
  Sizes s;
  if (sb[8] <= 1) s.offsets = sb[13], s.lengths = sb[14];
  else s.offsets = sb[9], s.lengths = sb[10];
  if (s.offsets < 2 || s.offsets > 8 || s.lengths < 2 || s.lengths > 8)
    fail(where, ": damaged superblock (sizes of offsets ", s.offsets, " and lengths ", s.lengths, ")");
  return s;
}

// Elements of a dataspace message (versions 1 and 2), or -1 when it cannot tell.
int64_t dataspace_elements(const uint8_t* d, size_t size, size_t lengths) {
  if (size < 4) return -1;
  const unsigned version = d[0], rank = d[1];
  if (version == 2 && d[3] == 2) return 0;  // the null dataspace
  const size_t first = version == 1 ? 8 : version == 2 ? 4 : 0;
  if (first == 0 || first + rank * lengths > size) return -1;
  uint64_t n = 1;
  for (unsigned r = 0; r < rank; ++r) {
    const uint64_t dim = little_endian(d + first + r * lengths, lengths);
    if (dim != 0 && n > (uint64_t(1) << 40) / dim) return -1;
    n *= dim;
  }
  return int64_t(n);
}

// Name, datatype, dataspace and data of an attribute message must all lie inside it: HDF5 copies
// nelements * datatype size bytes of data out of the message without checking.
void check_attribute(const uint8_t* m, size_t size, size_t lengths, const std::string& where, uint64_t at) {
  auto damaged = [&](auto&&... why) { fail(where, ": damaged attribute message at byte ", at, " (", why..., ")"); };
  if (size < 8) damaged(size, " bytes");
  const unsigned version = m[0];
  const size_t name = little_endian(m + 2, 2), type = little_endian(m + 4, 2), space = little_endian(m + 6, 2);
  if (version < 1 || version > 3) damaged("version ", version);
  const bool padded = version == 1, shared = version >= 2 && (m[1] & 0x03);
  auto span = [&](size_t n) { return padded ? pad8(n) : n; };
  const size_t type_at = (version == 3 ? 9 : 8) + span(name), space_at = type_at + span(type),
               data_at = space_at + span(space);
  if (data_at > size) damaged("its parts take ", data_at, " of ", size, " bytes");
  if (shared || type < 8) return;  // a shared datatype or dataspace: HDF5 reads it from elsewhere
  const unsigned type_class = m[type_at] & 0x0f;
  if (type_class == 9) return;  // variable-length data: references, sized differently in memory
  const uint64_t type_size = little_endian(m + type_at + 4, 4);
  const int64_t elements = dataspace_elements(m + space_at, space, lengths);
  if (elements < 0) damaged("an unreadable dataspace");
  if (elements > 0 && type_size > (size - data_at) / uint64_t(elements))
    damaged(elements, " values of ", type_size, " bytes in ", size - data_at, " bytes of data");
}

// A chunked layout's chunk dimensions: each at least 1 and inside the message (versions 1-3; HDF5
// divides the dataset's dimensions by them when it opens the dataset).
void check_layout(const uint8_t* m, size_t size, size_t offsets, const std::string& where, uint64_t at) {
  auto damaged = [&](auto&&... why) { fail(where, ": damaged data layout message at byte ", at, " (", why..., ")"); };
  if (size < 2) damaged(size, " bytes");
  const unsigned version = m[0];
  size_t ndims = 0, dims_at = 0;
  if (version == 1 || version == 2) {  // version, dimensionality, class, 5 reserved, address unless compact
    if (size < 8) damaged(size, " bytes");
    if (m[2] != 2) return;
    ndims = m[1], dims_at = 8 + offsets;
  } else if (version == 3) {  // version, class, then for chunked: dimensionality, address, dimensions
    if (m[1] != 2) return;
    if (size < 3) damaged(size, " bytes");
    ndims = m[2], dims_at = 3 + offsets;
  } else {
    return;  // version 4 lives in checksummed headers only
  }
  if (ndims < 1 || ndims > 33) damaged(ndims, " chunk dimensions");
  if (dims_at + 4 * ndims > size) damaged(ndims, " chunk dimensions in ", size, " bytes");
  for (size_t d = 0; d < ndims; ++d)
    if (little_endian(m + dims_at + 4 * d, 4) == 0) damaged("chunk dimension ", d, " is 0");
}

// The free list of an old-style group's local heap (File Format Specification III.D): a chain of
// (offset of the next free block, size) pairs inside the heap's data segment, ended by offset 1 (HDF5's
// H5HL_FREE_NULL). libhdf5 1.10.8 follows the chain without looking for a cycle, allocating a node per
// step, so a cyclic list holds tens of GB before the allocation fails. Refused: a chain with more
// blocks than the segment can hold (each free block takes at least two lengths), a block whose two
// lengths run past the segment, and a segment above kMaxHeaderBytes (HDF5 allocates it whole on every
// lookup; a group's member names take kilobytes). What HDF5 checks itself (an offset past the
// segment, a segment past the file) is left to it.
void check_local_heap(const std::string& path, uint64_t addr, const Sizes& sizes, const std::string& where) {
  const size_t L = sizes.lengths, O = sizes.offsets;
  std::vector<uint8_t> prefix(8 + 2 * L + O);
  if (!read_file_bytes(path, addr, prefix.data(), prefix.size()) || std::memcmp(prefix.data(), "HEAP", 4) != 0) return;
  const uint64_t data_size = little_endian(&prefix[8], L), head = little_endian(&prefix[8 + L], L);
  const uint64_t data_addr = little_endian(&prefix[8 + 2 * L], O);
  if (data_size > kMaxHeaderBytes) fail(where, ": damaged group (a local heap of ", data_size, " bytes)");
  std::vector<uint8_t> data(data_size);
  if (data_size == 0 || !read_file_bytes(path, data_addr, data.data(), data.size())) return;  // HDF5 refuses it
  const uint64_t most = data_size / (2 * L) + 1;
  uint64_t block = head, steps = 0;
  while (block != 1 && block < data_size) {
    if (block + 2 * L > data_size) fail(where, ": damaged group (a free block of its local heap past the heap's end)");
    if (++steps > most) fail(where, ": damaged group (the free list of its local heap runs in a cycle)");
    block = little_endian(&data[block], L);
  }
}

// Walks the messages of the version-1 object header at `addr` (continuation blocks included) and
// checks the attribute and layout messages in it, and with `heaps` the local heap a symbol-table
// message points at (an old-style group's); a version-2 header is left to its checksum.
void check_header_at(const std::string& path, uint64_t addr, const std::string& where, bool heaps) {
  uint8_t prefix[16];
  if (!read_file_bytes(path, addr, prefix, sizeof(prefix))) return;  // HDF5 read it: not ours to judge
  if (prefix[0] != 1) return;  // "OHDR": a version-2 header, checksummed
  const std::optional<Sizes> found = superblock_sizes(path, where);
  if (!found) return;
  const Sizes sizes = *found;
  const size_t messages = little_endian(prefix + 2, 2);
  // Blocks of messages: the header's own (after its 16-byte prefix), then continuation blocks.
  std::vector<std::pair<uint64_t, uint64_t>> blocks{{addr + 16, little_endian(prefix + 8, 4)}};
  size_t seen = 0;
  uint64_t total = 0;  // bytes of header read so far: HDF5 objects' headers are a few kB
  std::vector<uint8_t> block;
  std::vector<uint64_t> heap_addrs;
  for (size_t b = 0; b < blocks.size() && seen < messages; ++b) {
    const auto [start, length] = blocks[b];
    total += length;
    if (length > kMaxHeaderBytes || total > kMaxHeaderBytes)
      fail(where, ": damaged object header (", total, " bytes of header blocks)");
    block.resize(length);
    if (!read_file_bytes(path, start, block.data(), block.size()))
      fail(where, ": damaged object header (a block past the end of the file)");
    for (size_t off = 0; off + 8 <= block.size() && seen < messages; ++seen) {
      const uint16_t type = uint16_t(little_endian(&block[off], 2));
      const size_t size = little_endian(&block[off + 2], 2);
      if (off + 8 + size > block.size())
        fail(where, ": damaged object header (a message of ", size, " bytes past its block)");
      const uint8_t* data = &block[off + 8];
      const bool shared = block[off + 4] & 0x02;  // the message body is a reference, not an attribute
      if (type == kAttribute && !shared) check_attribute(data, size, sizes.lengths, where, start + off);
      if (type == kLayout) check_layout(data, size, sizes.offsets, where, start + off);
      if (heaps && type == kSymbolTable && size >= 2 * sizes.offsets) heap_addrs.push_back(little_endian(data + sizes.offsets, sizes.offsets));
      if (type == kContinuation) {
        if (size < sizes.offsets + sizes.lengths) fail(where, ": damaged object header (continuation message)");
        blocks.emplace_back(little_endian(data, sizes.offsets), little_endian(data + sizes.offsets, sizes.lengths));
      }
      off += 8 + size;
    }
  }
  for (const uint64_t heap : heap_addrs) check_local_heap(path, heap, sizes, where);
}

}  // namespace

namespace {
void check_location_header(const Location& loc, bool heaps) {
  const std::string where = loc.path().empty() ? loc.file() : cat(loc.file(), ": '", loc.path(), "'");
  H5O_info_t info;
  if (H5Oget_info2(loc.id(), &info, H5O_INFO_BASIC) < 0) fail(where, ": cannot read the object header (damaged file?)");
  check_header_at(loc.file(), info.addr, where, heaps);
}
}  // namespace

void check_object_header(const Location& loc) { check_location_header(loc, false); }

void check_group_header(const Location& group) { check_location_header(group, true); }

void check_dataset_header(const Location& loc, const std::string& name) {
  H5O_info_t info;
  if (H5Oget_info_by_name2(loc.id(), name.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0)
    fail(loc.where(name), ": cannot read the object header (damaged file?)");
  check_header_at(loc.file(), info.addr, loc.where(name), false);
}

}  // namespace tddm::h5
