// Counting replacement of the C allocator for the zero-heap tests (see alloc_counter.hpp).
// Must not allocate, lock or call anything that could allocate: only atomics, memcpy/memset, write(2).
#include "tests/support/alloc_counter.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace {

constexpr std::size_t kArenaBytes = std::size_t{64} << 20;    // 64 MiB of .bss, touched only when used
constexpr std::size_t kMinAlign = alignof(std::max_align_t);  // 16 on x86_64 and aarch64

// Header stored just before every block: the requested size (for realloc and malloc_usable_size).
struct alignas(kMinAlign) Header {
  std::size_t size;
};
static_assert(sizeof(Header) == kMinAlign);

alignas(4096) unsigned char g_arena[kArenaBytes];
std::atomic<std::size_t> g_top{0};
std::atomic<std::uint64_t> g_allocations{0};
std::atomic<std::uint64_t> g_frees{0};
std::atomic<std::uint64_t> g_bytes{0};
// Static TLS of the executable (initial-exec): reading or writing it never calls the allocator.
thread_local std::uint64_t t_allocations = 0;

[[noreturn]] void die(const char* msg) {
  const ssize_t n = ::write(2, msg, std::strlen(msg));
  (void)n;
  _exit(98);
}

// A block of `size` bytes whose start is a multiple of `align` (a power of two >= kMinAlign).
void* arena_alloc(std::size_t size, std::size_t align) {
  if (align < kMinAlign) align = kMinAlign;
  if (size > kArenaBytes) return nullptr;
  const std::size_t need = size + align + sizeof(Header);
  const std::size_t start = g_top.fetch_add(need, std::memory_order_relaxed);
  if (start + need > kArenaBytes) die("alloc_counter: arena exhausted (raise kArenaBytes)\n");
  const auto base = reinterpret_cast<std::uintptr_t>(g_arena + start) + sizeof(Header);
  const std::uintptr_t user = (base + align - 1) & ~(static_cast<std::uintptr_t>(align) - 1);
  reinterpret_cast<Header*>(user)[-1].size = size;
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  ++t_allocations;
  g_bytes.fetch_add(size, std::memory_order_relaxed);
  return reinterpret_cast<void*>(user);
}

std::size_t block_size(const void* p) { return static_cast<const Header*>(p)[-1].size; }

bool power_of_two(std::size_t x) { return x != 0 && (x & (x - 1)) == 0; }

}  // namespace

namespace wmr::test_support {

AllocCounts alloc_counts() {
  return AllocCounts{g_allocations.load(std::memory_order_relaxed), g_frees.load(std::memory_order_relaxed),
                     g_bytes.load(std::memory_order_relaxed)};
}
std::uint64_t this_thread_allocations() { return t_allocations; }
std::uint64_t alloc_arena_used() { return g_top.load(std::memory_order_relaxed); }
std::uint64_t alloc_arena_capacity() { return kArenaBytes; }

}  // namespace wmr::test_support

// The replacement C allocator. C linkage, default visibility, so the C library and libstdc++ use it.
extern "C" {

void* malloc(std::size_t size) noexcept {
  void* p = arena_alloc(size, kMinAlign);
  if (p == nullptr) errno = ENOMEM;
  return p;
}

void free(void* p) noexcept {
  if (p != nullptr) g_frees.fetch_add(1, std::memory_order_relaxed);  // memory is never reused
}

void* calloc(std::size_t n, std::size_t size) noexcept {
  std::size_t total = 0;
  if (__builtin_mul_overflow(n, size, &total)) {
    errno = ENOMEM;
    return nullptr;
  }
  void* p = malloc(total);
  if (p != nullptr) std::memset(p, 0, total);
  return p;
}

void* realloc(void* old, std::size_t size) noexcept {
  if (old == nullptr) return malloc(size);
  if (size == 0) {
    free(old);
    return nullptr;
  }
  void* p = malloc(size);
  if (p == nullptr) return nullptr;
  const std::size_t keep = block_size(old) < size ? block_size(old) : size;
  std::memcpy(p, old, keep);
  free(old);
  return p;
}

void* aligned_alloc(std::size_t align, std::size_t size) noexcept {
  if (!power_of_two(align)) {
    errno = EINVAL;
    return nullptr;
  }
  void* p = arena_alloc(size, align);
  if (p == nullptr) errno = ENOMEM;
  return p;
}

void* memalign(std::size_t align, std::size_t size) noexcept { return aligned_alloc(align, size); }

int posix_memalign(void** out, std::size_t align, std::size_t size) noexcept {
  if (!power_of_two(align) || align % sizeof(void*) != 0) return EINVAL;
  void* p = arena_alloc(size, align);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}

void* valloc(std::size_t size) noexcept { return aligned_alloc(4096, size); }

void* pvalloc(std::size_t size) noexcept { return aligned_alloc(4096, (size + 4095) & ~std::size_t{4095}); }

std::size_t malloc_usable_size(void* p) noexcept { return p == nullptr ? 0 : block_size(p); }

}  // extern "C"
