// Counting heap shim for the zero-heap tests: alloc_counter.cpp replaces the C allocator (malloc, free,
// calloc, realloc, aligned_alloc, memalign, posix_memalign, valloc, pvalloc, malloc_usable_size) of the
// whole program, so every allocation is counted: operator new (libstdc++ calls malloc), Eigen's
// aligned_malloc, and the C library's own. Works for dynamic links (ELF interposition) and fully static
// ones (glibc's documented malloc replacement): link alloc_counter.cpp into the test executable only.
//
// The allocator is a lock-free bump arena that never reuses memory (free only counts): simple enough to
// be obviously correct, and a test run allocates little.
#pragma once

#include <cstdint>

namespace wmr::test_support {

struct AllocCounts {
  std::uint64_t allocations = 0;  // successful malloc/calloc/realloc/aligned calls (realloc counts once)
  std::uint64_t frees = 0;        // free() of a non-null pointer
  std::uint64_t bytes = 0;        // bytes requested by those allocations
};

[[nodiscard]] AllocCounts alloc_counts();

// Allocations made by the calling thread only (a test's helper threads may allocate freely).
[[nodiscard]] std::uint64_t this_thread_allocations();

// Bytes of the arena used so far and its capacity (exhaustion aborts the program with a message).
[[nodiscard]] std::uint64_t alloc_arena_used();
[[nodiscard]] std::uint64_t alloc_arena_capacity();

}  // namespace wmr::test_support
