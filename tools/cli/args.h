// Command-line arguments of the bodyfit CLI: a subcommand, then --name value options.
#pragma once

#include <map>
#include <set>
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

// The options a command takes, as its entry in the usage text shows them.
struct CommandOptions {
  std::set<std::string> names;  // every option, flags included
  std::set<std::string> flags;  // shown as "[--name]": takes no value
};

// Per command listed under "commands:" in `usage`, every --name its entries show (a command may
// have several entries, e.g. estimate), together with those the "options:" section shows
// (--help; they take no value). An entry is a line indented by two spaces whose first word is the
// command, and the lines indented deeper that follow it.
std::map<std::string, CommandOptions> commandsInUsage(const std::string& usage);

// Reads argv ("<command> [--name value | --flag | positional]...") as `usage` describes it, so a
// command takes exactly the options its help shows: the help is the one list of what each
// command accepts, and a new command gets the check by documenting its options. InvalidArgument
// naming an option the command's entry does not show, or an option without its value. A name
// shown as a flag by any entry takes no value. A command the usage does not list is not checked
// (the caller reports it as unknown).
Result<Args> parseArgs(int argc, char** argv, const std::string& usage);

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
