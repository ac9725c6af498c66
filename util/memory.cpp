#include "util/memory.h"

#include <unistd.h>

namespace tddm {

double physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? double(pages) * double(page) : 64.0 * double(1ull << 30);
}

}  // namespace tddm
