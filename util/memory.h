// How much memory this machine has: what a size read from a file or a config is checked against
// before anything is allocated, so a corrupt header is an error naming it and not bad_alloc.
#pragma once

namespace tddm {

// Physical memory in bytes (64 GiB when the system does not say).
double physical_memory_bytes();

}  // namespace tddm
