#include "core/allocator.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace posemend {

void keep_freed_memory() {
#if defined(__GLIBC__)
  // Both calls only tune; a refusal (a value out of range for this glibc) leaves the default.
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, -1);
#endif
}

}  // namespace posemend
