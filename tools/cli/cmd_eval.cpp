// `bodyfit eval`: the estimation report (tools/eval/eval.h) for one or more models, as Markdown
// and JSON.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "bodyfit/model.h"
#include "cli/commands.h"
#include "eval/eval.h"
#include "io/file_io.h"

namespace bodyfit::cli {

namespace {

void printLine(const std::string& line) { std::fprintf(stderr, "eval: %s\n", line.c_str()); }

}  // namespace

int runEval(const Args& args) {
  if (!args.has("model") || !args.has("ansur") || !args.has("out"))
    return fail(args.command,
                Status(ErrorCode::kInvalidArgument,
                       "--model M[,M2...], --ansur DIR and --out PREFIX are required (writes "
                       "PREFIX.md and PREFIX.json; PREFIX may end in .md)"));
  eval::EvalOptions options;
  options.ansurDir = args.get("ansur");
  options.log = printLine;
  struct IntOpt {
    const char* name;
    int* target;
    int min;
  };
  for (IntOpt o :
       {IntOpt{"subjects", &options.ansurSubjects, 1}, IntOpt{"threads", &options.threads, 1},
        IntOpt{"fresh-bodies", &options.freshBodies, 1},
        IntOpt{"max-held-out", &options.maxHeldOut, 0},
        IntOpt{"timing-subjects", &options.timingSubjects, 0}}) {
    auto v = integerOption(args, o.name, *o.target, o.min);
    if (v.isOk() && v.value() > 1000000)
      v = Status(ErrorCode::kInvalidArgument, "--" + std::string(o.name) + " must be ≤ 1000000");
    if (!v.isOk()) return fail(args.command, v.status());
    *o.target = static_cast<int>(v.value());
  }
  auto freshSeed = integerOption(args, "fresh-seed", static_cast<long long>(options.freshSeed));
  if (!freshSeed.isOk()) return fail(args.command, freshSeed.status());
  options.freshSeed = static_cast<uint64_t>(freshSeed.value());
  const std::string heldOut = args.get("held-out", "auto");
  options.populationFile = args.get("population");
  if (heldOut == "auto") {
    options.heldOut = eval::HeldOutSource::kAuto;
  } else if (heldOut == "file") {
    options.heldOut = eval::HeldOutSource::kFile;
  } else if (heldOut == "rebuild") {
    options.heldOut = eval::HeldOutSource::kRebuild;
  } else if (heldOut == "fresh") {
    options.heldOut = eval::HeldOutSource::kFresh;
  } else if (heldOut == "none") {
    options.heldOut = eval::HeldOutSource::kNone;
  } else {
    return fail(
        args.command,
        Status(ErrorCode::kInvalidArgument,
               "--held-out must be auto, file, rebuild, fresh or none, not '" + heldOut + "'"));
  }
  options.checkIntersections = args.get("check-intersections", "1") != "0";
  // Estimation options, for measuring alternatives (docs/evaluation.md).
  for (const auto& [name, target] : std::vector<std::pair<const char*, double*>>{
           {"prior-weight", &options.tuning.priorWeight},
           {"observation-noise", &options.tuning.observationNoise},
           {"max-mahalanobis", &options.tuning.maxMahalanobis}}) {
    auto v = numberOption(args, name, *target);
    if (v.isOk() && v.value() < 0)
      v = Status(ErrorCode::kInvalidArgument,
                 std::string("--") + name + " must be a number ≥ 0, not '" + args.get(name) + "'");
    if (!v.isOk()) return fail(args.command, v.status());
    *target = v.value();
  }

  std::vector<std::string> paths;
  {
    std::istringstream list(args.get("model"));
    std::string p;
    while (std::getline(list, p, ','))
      if (!p.empty()) paths.push_back(p);
  }
  std::vector<ShapeModel> models;
  for (const std::string& path : paths) {
    auto model = readModel(path);
    if (!model.isOk()) return fail(args.command, model.status());
    models.push_back(std::move(model).value());
  }
  Result<BodyBasis> basis = Status(ErrorCode::kInvalidArgument, "unused");
  if (options.heldOut != eval::HeldOutSource::kNone) {
    basis = loadBasis(args);
    if (!basis.isOk()) return fail(args.command, basis.status());
    options.basis = &basis.value();
    auto definitions = loadDefinitions(args);
    if (!definitions.isOk()) return fail(args.command, definitions.status());
    options.populationDefinitions = definitions.value();
    auto stats = io::readTextFile(args.get("ansur-stats", "data/ansur2_stats.json"));
    if (!stats.isOk()) return fail(args.command, stats.status());
    options.ansurStatsJson = stats.value();
  }
  std::vector<eval::ModelInput> inputs;
  for (std::size_t i = 0; i < models.size(); ++i) inputs.push_back({paths[i], &models[i]});
  auto report = eval::evaluate(inputs, options);
  if (!report.isOk()) return fail(args.command, report.status());
  std::string prefix = args.get("out");
  for (const char* ext : {".md", ".json"})
    if (prefix.size() > std::string(ext).size() &&
        prefix.compare(prefix.size() - std::string(ext).size(), std::string::npos, ext) == 0)
      prefix.resize(prefix.size() - std::string(ext).size());
  if (Status s = io::writeTextFile(prefix + ".md", report.value().markdown); !s.isOk())
    return fail(args.command, s);
  if (Status s = io::writeTextFile(prefix + ".json", report.value().json); !s.isOk())
    return fail(args.command, s);
  std::printf("%s.md, %s.json\n", prefix.c_str(), prefix.c_str());
  return 0;
}

}  // namespace bodyfit::cli
