// Small kernels the DEM's force loops share (world.cpp, contacts.cpp); internal to the core.
#pragma once

namespace clumpcore::dem::kernel {

inline double crs(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

// Gathers through the pair lists (the second pebble of a pair, a body's pair outputs) miss the
// cache on large scenes; a read hint this many pairs ahead hides most of that (bench_step.py).
// A hint changes no value.
constexpr int kAhead = 16;
template <class T>
inline void prefetch(const T* p) {
#if defined(__GNUC__) || defined(__clang__)
  __builtin_prefetch(p, 0, 1);
#else
  (void)p;
#endif
}

}  // namespace clumpcore::dem::kernel
