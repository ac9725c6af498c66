// Checks of HDF5 object headers that libhdf5 1.10.8 does not make before it parses them
// (util/h5_headers.cpp says which and why).
#pragma once
#include "util/h5.h"

namespace tddm::h5 {

// Throws, naming the file and object, when a version-1 object header holds an attribute message
// whose parts do not fit in it; version-2 headers are left to HDF5's checksum.
void check_object_header(const Location& loc);
// check_object_header, and (an old-style group's) the local heap its symbol-table message points at:
// a free list that runs in a cycle or past the heap is refused. File::open_read runs it on the root
// group and Group::open on each group, before any name is looked up in them.
void check_group_header(const Location& group);
// The same for dataset `name` of `loc` before it is opened, its data layout message included: a
// chunk dimension of 0 (or one outside the message) is refused, where libhdf5 1.10.8 would divide
// by it in H5Dopen2 (SIGFPE).
void check_dataset_header(const Location& loc, const std::string& name);

}  // namespace tddm::h5
