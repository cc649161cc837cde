// Shared by the benchmarks: the process's peak resident memory.
#pragma once

#include <sys/resource.h>

namespace facemo::bench {

inline double PeakRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

}  // namespace facemo::bench
