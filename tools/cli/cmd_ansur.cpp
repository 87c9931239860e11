// `bodyfit ansur-stats`: per-sex statistics of the catalogue measurements in the ANSUR II CSVs.
#include <cstdio>

#include "ansur/ansur_stats.h"
#include "cli/commands.h"
#include "io/file_io.h"

namespace bodyfit::cli {

int runAnsurStats(const Args& args) {
  if (!args.has("ansur"))
    return fail(args.command,
                Status(ErrorCode::kInvalidArgument,
                       "--ansur DIR is required (the folder holding ANSUR_II_FEMALE_Public.csv and "
                       "ANSUR_II_MALE_Public.csv, e.g. data/ansur2)"));
  auto sexes = ansur::computeFolderStatistics(args.get("ansur"));
  if (!sexes.isOk()) return fail(args.command, sexes.status());
  const std::string out = args.get("out", "data/ansur2_stats.json");
  if (Status s = io::writeTextFile(out, ansur::toJson(sexes.value())); !s.isOk())
    return fail(args.command, s);

  std::string counts, omitted;
  for (const ansur::SexStatistics& s : sexes.value())
    counts += (counts.empty() ? "" : ", ") + std::to_string(s.rowCount) + " " + s.sex;
  for (const ansur::Omitted& o : ansur::kOmitted)
    omitted += (omitted.empty() ? "" : ", ") + std::string(o.name);
  // kVariables ends with age, which is not a catalogue measurement.
  std::printf("ansur-stats: %s: %s subjects; %zu measurements + age (no ANSUR column: %s)\n",
              out.c_str(), counts.c_str(), ansur::kVariables.size() - 1, omitted.c_str());
  return 0;
}

}  // namespace bodyfit::cli
