#include "cli/args.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace bodyfit::cli {

Result<Args> parseArgs(int argc, char** argv, const std::vector<std::string>& flags) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && a.size() > 2) {
      const std::string name = a.substr(2);
      if (std::find(flags.begin(), flags.end(), name) != flags.end()) {
        args.options[name] = "";
      } else if (i + 1 < argc) {
        args.options[name] = argv[++i];
      } else {
        return Status(ErrorCode::kInvalidArgument, "option --" + name + " needs a value");
      }
    } else if (args.command.empty()) {
      args.command = a;
    } else {
      args.positional.push_back(a);
    }
  }
  return args;
}

Result<SliderValues> parseSliderList(const std::string& text) {
  SliderValues values;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, comma - start);
    start = comma + 1;
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      return Status(ErrorCode::kInvalidArgument,
                    "--set item '" + item + "' is not name=value (e.g. gender=1,height=0.7)");
    const std::string valueText = item.substr(eq + 1);
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(valueText.c_str(), &end);
    if (valueText.empty() || *end != '\0' || errno == ERANGE)
      return Status(ErrorCode::kInvalidArgument,
                    "--set item '" + item + "': '" + valueText + "' is not a number");
    values[item.substr(0, eq)] = v;
  }
  return values;
}

Result<long long> integerOption(const Args& args, const std::string& name, long long fallback,
                                long long min) {
  if (!args.has(name)) return fallback;
  const std::string text = args.get(name);
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != 0 || errno == ERANGE || v < min)
    return Status(ErrorCode::kInvalidArgument, "--" + name + " must be an integer ≥ " +
                                                   std::to_string(min) + ", got '" + text + "'");
  return v;
}

Result<double> numberOption(const Args& args, const std::string& name, double fallback) {
  if (!args.has(name)) return fallback;
  const std::string text = args.get(name);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != 0 || !std::isfinite(v))
    return Status(ErrorCode::kInvalidArgument,
                  "--" + name + " must be a finite number, got '" + text + "'");
  return v;
}

const char* toolVersion() {
#ifdef BODYFIT_VERSION
  return BODYFIT_VERSION;
#else
  return "unknown";
#endif
}

}  // namespace bodyfit::cli
