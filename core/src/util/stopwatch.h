// Elapsed wall time on the steady clock, for the timings reports and budgets use.
#pragma once

#include <chrono>

namespace bodyfit {

using SteadyClock = std::chrono::steady_clock;

inline double msSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

inline double secondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

// Started when made; restart() begins a new interval.
class Stopwatch {
 public:
  double ms() const { return msSince(start_); }
  double seconds() const { return secondsSince(start_); }
  void restart() { start_ = SteadyClock::now(); }

 private:
  SteadyClock::time_point start_ = SteadyClock::now();
};

}  // namespace bodyfit
