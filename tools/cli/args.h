// Command-line arguments of the bodyfit CLI: a subcommand, then --name value options.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "bodyfit/body_basis.h"
#include "bodyfit/status.h"

namespace bodyfit::cli {

struct Args {
  std::string command;
  std::map<std::string, std::string> options;  // "--out x" → options["out"] = "x"
  std::vector<std::string> positional;

  bool has(const std::string& name) const { return options.count(name) > 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const {
    auto it = options.find(name);
    return it == options.end() ? fallback : it->second;
  }
};

// Options listed in `flags` take no value. InvalidArgument on an option without its value.
Result<Args> parseArgs(int argc, char** argv, const std::vector<std::string>& flags);

// "--name N": the fallback when absent, else an integer ≥ min / a finite number; InvalidArgument
// naming the option and what it must be.
Result<long long> integerOption(const Args& args, const std::string& name, long long fallback,
                                long long min = 0);
Result<double> numberOption(const Args& args, const std::string& name, double fallback);

// The tool's version (CMake's project version), recorded in model provenance.
const char* toolVersion();

// "gender=1,height=0.7,measure-waist=-0.3" → values. InvalidArgument naming the bad item.
Result<SliderValues> parseSliderList(const std::string& text);

}  // namespace bodyfit::cli
