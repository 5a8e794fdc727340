// Small helpers shared by the megakernel and wavefront host paths.
#pragma once

#include <chrono>
#include <cstddef>

namespace spmmrt {

inline double now_ms() {
  using namespace std::chrono;
  return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

inline size_t round_up(size_t n, size_t m) { return (n + m - 1) / m * m; }

}  // namespace spmmrt
