#include "alloc_counter.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define AUV_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define AUV_TEST_ASAN 1
#endif
#endif

#if defined(__GLIBC__) && !defined(AUV_TEST_ASAN)
#define AUV_TEST_HOOK_MALLOC 1
#endif

namespace {

std::atomic<std::uint64_t> g_allocations{0};

inline void count_one() {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
}

#if defined(AUV_TEST_HOOK_MALLOC)
extern "C" {
// glibc's own allocator entry points (exported since GLIBC_2.2.5): their reserved names are
// glibc's, so bugprone-reserved-identifier is suppressed on each.
// NOLINTBEGIN(bugprone-reserved-identifier)
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* ptr);
// NOLINTEND(bugprone-reserved-identifier)
}
inline void* raw_alloc(std::size_t size) {
  return __libc_malloc(size);
}
inline void* raw_aligned_alloc(std::size_t alignment, std::size_t size) {
  return __libc_memalign(alignment, size);
}
inline void raw_free(void* ptr) {
  __libc_free(ptr);
}
std::size_t page_size() {
  const long page = sysconf(_SC_PAGESIZE);
  return page > 0 ? static_cast<std::size_t>(page) : 4096U;
}
#else
inline void* raw_alloc(std::size_t size) {
  return std::malloc(size);
}
inline void* raw_aligned_alloc(std::size_t alignment, std::size_t size) {
  // aligned_alloc requires size to be a multiple of alignment.
  const std::size_t rounded = (size + alignment - 1U) / alignment * alignment;
  return std::aligned_alloc(alignment, rounded == 0U ? alignment : rounded);
}
inline void raw_free(void* ptr) {
  std::free(ptr);
}
#endif

void* counted_new(std::size_t size) {
  count_one();
  void* p = raw_alloc(size == 0U ? 1U : size);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  return p;
}

void* counted_new_nothrow(std::size_t size) noexcept {
  count_one();
  return raw_alloc(size == 0U ? 1U : size);
}

void* counted_new_aligned(std::size_t size, std::align_val_t align) {
  count_one();
  void* p = raw_aligned_alloc(static_cast<std::size_t>(align), size == 0U ? 1U : size);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  return p;
}

void* counted_new_aligned_nothrow(std::size_t size, std::align_val_t align) noexcept {
  count_one();
  return raw_aligned_alloc(static_cast<std::size_t>(align), size == 0U ? 1U : size);
}

}  // namespace

namespace auv::test {

std::uint64_t allocation_count() {
  return g_allocations.load(std::memory_order_relaxed);
}

bool malloc_family_hooked() {
#if defined(AUV_TEST_HOOK_MALLOC)
  return true;
#else
  return false;
#endif
}

}  // namespace auv::test

// Replaced global allocation functions ([new.delete]): every form.
void* operator new(std::size_t size) {
  return counted_new(size);
}
void* operator new[](std::size_t size) {
  return counted_new(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return counted_new_nothrow(size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return counted_new_nothrow(size);
}
void* operator new(std::size_t size, std::align_val_t align) {
  return counted_new_aligned(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return counted_new_aligned(size, align);
}
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return counted_new_aligned_nothrow(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return counted_new_aligned_nothrow(size, align);
}

void operator delete(void* ptr) noexcept {
  raw_free(ptr);
}
void operator delete[](void* ptr) noexcept {
  raw_free(ptr);
}
void operator delete(void* ptr, std::size_t) noexcept {
  raw_free(ptr);
}
void operator delete[](void* ptr, std::size_t) noexcept {
  raw_free(ptr);
}
void operator delete(void* ptr, const std::nothrow_t&) noexcept {
  raw_free(ptr);
}
void operator delete[](void* ptr, const std::nothrow_t&) noexcept {
  raw_free(ptr);
}
void operator delete(void* ptr, std::align_val_t) noexcept {
  raw_free(ptr);
}
void operator delete[](void* ptr, std::align_val_t) noexcept {
  raw_free(ptr);
}
void operator delete(void* ptr, std::size_t, std::align_val_t) noexcept {
  raw_free(ptr);
}
void operator delete[](void* ptr, std::size_t, std::align_val_t) noexcept {
  raw_free(ptr);
}
void operator delete(void* ptr, std::align_val_t, const std::nothrow_t&) noexcept {
  raw_free(ptr);
}
void operator delete[](void* ptr, std::align_val_t, const std::nothrow_t&) noexcept {
  raw_free(ptr);
}

#if defined(AUV_TEST_HOOK_MALLOC)
// The malloc family, interposed over glibc's for the whole process.
extern "C" {
void* malloc(std::size_t size) {
  count_one();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  count_one();
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) {
  count_one();
  return __libc_realloc(ptr, size);
}
void free(void* ptr) {
  __libc_free(ptr);
}
void* memalign(std::size_t alignment, std::size_t size) {
  count_one();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  count_one();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  count_one();
  if (alignment < sizeof(void*) || (alignment & (alignment - 1U)) != 0U) {
    return EINVAL;
  }
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) {
    return ENOMEM;
  }
  *out = p;
  return 0;
}
void* valloc(std::size_t size) {
  count_one();
  return __libc_memalign(page_size(), size);
}
void* pvalloc(std::size_t size) {
  count_one();
  const std::size_t page = page_size();
  return __libc_memalign(page, (size + page - 1U) / page * page);
}
}
#endif
