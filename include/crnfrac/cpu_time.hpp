#pragma once
// CPU time of the calling process: on a shared machine, wall time measures the other jobs too.
#include <ctime>

namespace crnfrac {

inline double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace crnfrac
