// Text for messages, without iostreams: the core links no stream library.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

namespace bodyfit {

// printf-style text; what would pass 255 characters is cut there.
template <typename... Args>
std::string formatText(const char* fmt, Args... args) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, fmt, args...);
  return buffer;
}

// A number as an error or warning shows it: one decimal ("55.3", "1650.0") below a million in
// magnitude, six significant digits beyond ("1e+308"), so that no value a caller passes makes a
// message hundreds of digits long.
inline std::string messageNumber(double v) {
  return formatText(std::fabs(v) < 1e6 ? "%.1f" : "%.6g", v);
}

}  // namespace bodyfit
