#include "cli/args.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace bodyfit::cli {

namespace {

// Every "--name" in `text`; a name directly followed by ']' is a flag.
void collectOptions(const std::string& text, CommandOptions& into) {
  for (std::size_t at = text.find("--"); at != std::string::npos; at = text.find("--", at)) {
    std::size_t end = at + 2;
    while (end < text.size() &&
           (std::isalnum(static_cast<unsigned char>(text[end])) || text[end] == '-'))
      ++end;
    if (end > at + 2) {
      const std::string name = text.substr(at + 2, end - at - 2);
      into.names.insert(name);
      if (end < text.size() && text[end] == ']') into.flags.insert(name);
    }
    at = end;
  }
}

std::size_t indentOf(const std::string& line) {
  const std::size_t first = line.find_first_not_of(' ');
  return first == std::string::npos ? line.size() : first;
}

std::string firstWord(const std::string& line) {
  const std::size_t start = indentOf(line);
  return line.substr(start, line.find(' ', start) - start);
}

std::string joinOptions(const std::set<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "--" : ", --") + n;
  return s;
}

// "--name value" pairs, flags and positional arguments, the first positional being the command.
Result<Args> readArgs(int argc, char** argv, const std::set<std::string>& flags) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && a.size() > 2) {
      const std::string name = a.substr(2);
      if (flags.count(name)) {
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

}  // namespace

std::map<std::string, CommandOptions> commandsInUsage(const std::string& usage) {
  std::map<std::string, CommandOptions> commands;
  CommandOptions global;
  CommandOptions* entry = nullptr;  // the command whose entry the current line continues
  std::istringstream lines(usage);
  std::string line, section;
  while (std::getline(lines, line)) {
    const std::size_t indent = indentOf(line);
    if (indent == line.size()) continue;
    if (indent == 0) section = line;
    if (section == "options:") collectOptions(line, global);
    if (section != "commands:" || indent < 2) continue;
    if (indent == 2) entry = &commands[firstWord(line)];
    if (entry) collectOptions(line, *entry);
  }
  global.flags = global.names;
  for (auto& [name, options] : commands) {
    options.names.insert(global.names.begin(), global.names.end());
    options.flags.insert(global.flags.begin(), global.flags.end());
  }
  return commands;
}

Result<Args> parseArgs(int argc, char** argv, const std::string& usage) {
  const std::map<std::string, CommandOptions> commands = commandsInUsage(usage);
  std::set<std::string> flags;
  for (const auto& [command, options] : commands)
    flags.insert(options.flags.begin(), options.flags.end());
  BODYFIT_ASSIGN_OR_RETURN(Args args, readArgs(argc, argv, flags));
  const auto command = commands.find(args.command);
  if (command == commands.end()) return args;
  std::set<std::string> unknown;
  for (const auto& [name, value] : args.options)
    if (!command->second.names.count(name)) unknown.insert(name);
  if (!unknown.empty())
    return Status(ErrorCode::kInvalidArgument,
                  std::string(unknown.size() == 1 ? "unknown option " : "unknown options ") +
                      joinOptions(unknown) + ": bodyfit " + args.command + " takes " +
                      joinOptions(command->second.names) + " (bodyfit --help)");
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
