// Thread counts given by users: 0 means all cores; anything else is checked against a limit,
// because the OpenMP runtime dies (SIGSEGV) when it cannot create the threads it is asked for.
#pragma once

#include <algorithm>
#include <string>

#include "clumpcore/geometry.hpp"  // InputError

#ifdef CLUMPCORE_OPENMP
#include <omp.h>
#endif

namespace clumpcore {

/// Most threads one call may ask for: 8 per core, and never fewer than 64.
inline int thread_limit() {
#ifdef CLUMPCORE_OPENMP
  return std::max(64, 8 * omp_get_num_procs());
#else
  return 64;
#endif
}

/// Checks ``requested`` (0: all cores) and returns the count to run with; an InputError
/// naming ``what``, the count and the limit when it is negative or above thread_limit().
inline int resolve_threads(int requested, const std::string& what) {
  if (requested < 0)
    throw InputError(what + ": threads must be >= 0 (0: all cores), got " + std::to_string(requested));
  if (requested > thread_limit())
    throw InputError(what + ": threads = " + std::to_string(requested) + " is above the limit of " +
                     std::to_string(thread_limit()) + " (8 per core, at least 64)");
#ifdef CLUMPCORE_OPENMP
  return requested > 0 ? requested : omp_get_max_threads();
#else
  return 1;
#endif
}

}  // namespace clumpcore
