// The one clock of the compiled core: steady (monotonic) seconds, for tick timings and time budgets.
#pragma once

#include <chrono>

namespace qposc {

inline double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace qposc
