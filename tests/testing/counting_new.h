// A counting global operator new for the allocation tests. Include it in exactly one file of
// a test binary: it replaces the global allocation functions of that binary.
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace bullet_ext::testing {
inline std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  ++bullet_ext::testing::g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
