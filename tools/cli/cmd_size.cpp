// The sizing commands: `size` (a recommendation as JSON), `sizing` (a sizing file from a mesh
// model), `size-charts` (the ANSUR II-built example charts) and `eval-sizing` (docs/sizing.md).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>

#include "bodyfit/sizing.h"
#include "cli/commands.h"
#include "io/file_io.h"
#include "sizing/ansur_charts.h"
#include "sizing/sizing_eval.h"

namespace bodyfit::cli {
namespace fs = std::filesystem;

namespace {

constexpr const char* kAnsurDir = "data/ansur2";
constexpr const char* kSizingDir = "data/sizing";
constexpr const char* kChartDir = "data/size-charts";

Result<SizingModel> loadSizingFile(const std::string& path) {
  BODYFIT_ASSIGN_OR_RETURN(const std::string text, io::readTextFile(path));
  Result<SizingModel> model = SizingModel::fromJson(text);
  if (!model.isOk()) return Status(model.status().code(), path + ": " + model.status().message());
  return model;
}

// --sizing S, or the sizing model of --model M.
Result<SizingModel> sizingFromArgs(const Args& args) {
  if (args.has("sizing")) return loadSizingFile(args.get("sizing"));
  if (!args.has("model"))
    return Status(ErrorCode::kInvalidArgument,
                  "--sizing FILE or --model FILE is required (e.g. data/sizing/female.json)");
  BODYFIT_ASSIGN_OR_RETURN(const ShapeModel mesh, loadModel(args));
  return sizingModelFromShapeModel(mesh, args.get("sex"));
}

Result<SizeChart> loadChart(const std::string& path, const SizingModel& model) {
  BODYFIT_ASSIGN_OR_RETURN(const std::string text, io::readTextFile(path));
  Result<SizeChart> chart = parseSizeChart(text, model);
  if (!chart.isOk()) return Status(chart.status().code(), path + ": " + chart.status().message());
  return chart;
}

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size() && !text.empty()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    out.push_back(text.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

Result<SizeRequest> requestFromArgs(const Args& args) {
  if (!args.has("measurements"))
    return Status(ErrorCode::kInvalidArgument, "--measurements in.json is required");
  SizeRequest request;
  BODYFIT_ASSIGN_OR_RETURN(MeasurementValues values, readMeasurements(args.get("measurements")));
  request.entered = std::map<std::string, double>(values.begin(), values.end());
  BODYFIT_ASSIGN_OR_RETURN(request.fit, parseFitPreference(args.get("fit", "regular")));
  request.inStock = splitList(args.get("in-stock"));
  BODYFIT_ASSIGN_OR_RETURN(request.entrySdOverride, numberOption(args, "entry-sd", -1));
  BODYFIT_ASSIGN_OR_RETURN(const long long ask, integerOption(args, "ask-next", 1));
  request.askNext = ask != 0;
  return request;
}

// The sizing model of each sex in `dir` (female.json, male.json).
Result<std::map<std::string, SizingModel>> loadSizingDir(const std::string& dir) {
  std::map<std::string, SizingModel> models;
  for (const char* sex : {"female", "male"}) {
    BODYFIT_ASSIGN_OR_RETURN(
        SizingModel m, loadSizingFile((fs::path(dir) / (std::string(sex) + ".json")).string()));
    models.emplace(sex, std::move(m));
  }
  return models;
}

}  // namespace

int runSize(const Args& args) {
  auto model = sizingFromArgs(args);
  if (!model.isOk()) return fail(args.command, model.status());
  if (!args.has("chart"))
    return fail(args.command, Status(ErrorCode::kInvalidArgument, "--chart FILE is required"));
  auto chart = loadChart(args.get("chart"), model.value());
  if (!chart.isOk()) return fail(args.command, chart.status());
  auto request = requestFromArgs(args);
  if (!request.isOk()) return fail(args.command, request.status());
  auto r = recommendSize(model.value(), chart.value(), request.value());
  if (!r.isOk()) return fail(args.command, r.status());
  std::printf("%s\n", recommendationToJson(r.value()).c_str());
  return 0;
}

int runSizing(const Args& args) {
  if (!args.has("out"))
    return fail(args.command, Status(ErrorCode::kInvalidArgument, "--out FILE is required"));
  auto model = sizingFromArgs(args);
  if (!model.isOk()) return fail(args.command, model.status());
  const std::string text = model.value().toJson();
  if (Status s = io::writeTextFile(args.get("out"), text); !s.isOk()) return fail(args.command, s);
  std::printf("sizing: %s: %s, %zu measurements, %zu bytes\n", args.get("out").c_str(),
              model.value().sex().c_str(), model.value().measurements().size(), text.size());
  return 0;
}

int runSizeCharts(const Args& args) {
  const std::string outDir = args.get("out-dir", kChartDir);
  std::map<std::string, sizing_tools::SubjectHalves> halves;
  for (const sizing_tools::ChartSpec& spec : sizing_tools::ansurChartSpecs()) {
    if (!halves.count(spec.sex)) {
      auto h = sizing_tools::readSubjectHalves(args.get("ansur", kAnsurDir), spec.sex);
      if (!h.isOk()) return fail(args.command, h.status());
      halves.emplace(spec.sex, std::move(h).value());
    }
    auto text = sizing_tools::buildChart(spec, halves.at(spec.sex).build);
    if (!text.isOk()) return fail(args.command, text.status());
    const std::string path = (fs::path(outDir) / spec.file).string();
    if (Status s = io::writeTextFile(path, text.value()); !s.isOk()) return fail(args.command, s);
    std::printf("size-charts: %s\n", path.c_str());
  }
  return 0;
}

int runEvalSizing(const Args& args) {
  auto models = loadSizingDir(args.get("sizing-dir", kSizingDir));
  if (!models.isOk()) return fail(args.command, models.status());
  auto maxSubjects = integerOption(args, "max-subjects", 0);
  auto threads = integerOption(args, "threads", 2, 1);
  if (!maxSubjects.isOk()) return fail(args.command, maxSubjects.status());
  if (!threads.isOk()) return fail(args.command, threads.status());
  std::map<std::string, sizing_tools::SubjectHalves> halves;
  for (const char* sex : {"female", "male"}) {
    auto h = sizing_tools::readSubjectHalves(args.get("ansur", kAnsurDir), sex);
    if (!h.isOk()) return fail(args.command, h.status());
    halves.emplace(sex, std::move(h).value());
  }
  std::vector<std::string> files;
  const std::string chartDir = args.get("charts", kChartDir);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(chartDir, ec))
    if (entry.path().extension() == ".json") files.push_back(entry.path().string());
  if (ec || files.empty())
    return fail(args.command, Status(ErrorCode::kIo, chartDir + ": no *.json charts"));
  std::sort(files.begin(), files.end());
  std::vector<sizing_tools::ChartInput> inputs;
  for (const std::string& file : files) {
    auto text = io::readTextFile(file);
    if (!text.isOk()) return fail(args.command, text.status());
    // The chart's sex picks the model; a unisex chart is evaluated on women (the smaller half).
    auto chart = loadChart(file, models.value().at("female"));
    if (chart.isOk() && chart.value().sex == "male")
      chart = loadChart(file, models.value().at("male"));
    if (!chart.isOk()) return fail(args.command, chart.status());
    const std::string sex = chart.value().sex == "male" ? "male" : "female";
    sizing_tools::ChartInput in;
    in.file = fs::path(file).filename().string();
    in.chart = std::move(chart).value();
    in.model = &models.value().at(sex);
    in.subjects = &halves.at(sex).evaluation;
    inputs.push_back(std::move(in));
  }
  sizing_tools::EvalOptions options;
  options.maxSubjects = static_cast<std::size_t>(maxSubjects.value());
  options.threads = static_cast<int>(threads.value());
  auto results = sizing_tools::evaluateSizing(inputs, options);
  if (!results.isOk()) return fail(args.command, results.status());
  const std::string prefix = args.get("out", "docs/sizing");
  if (Status s =
          io::writeTextFile(prefix + ".md", sizing_tools::sizingReportMarkdown(results.value()));
      !s.isOk())
    return fail(args.command, s);
  if (Status s =
          io::writeTextFile(prefix + ".json", sizing_tools::sizingReportJson(results.value()));
      !s.isOk())
    return fail(args.command, s);
  std::printf("eval-sizing: %s.md, %s.json (%zu charts)\n", prefix.c_str(), prefix.c_str(),
              results.value().size());
  return 0;
}

}  // namespace bodyfit::cli
