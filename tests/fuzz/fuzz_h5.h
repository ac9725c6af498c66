// HDF5 inputs reach the readers as in-memory file images (h5::register_file_image): the readers open
// them by path exactly as they open files, without a write to the file system per input.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "util/h5.h"

namespace tddm::fuzz {

// Registers the input under `path` for the lifetime of the object.
class H5Image {
 public:
  H5Image(std::string path, const uint8_t* data, size_t size) : path_(std::move(path)) {
    h5::register_file_image(path_, std::vector<uint8_t>(data, data + size));
  }
  ~H5Image() { h5::unregister_file_image(path_); }
  H5Image(const H5Image&) = delete;
  H5Image& operator=(const H5Image&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace tddm::fuzz
