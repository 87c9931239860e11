// `bodyfit estimate`: measurements in, a body out — one JSON of measurements, or a CSV batch for
// size configurators (one body per row, a summary CSV, both cores).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bodyfit/estimate.h"
#include "bodyfit/model.h"
#include "cli/commands.h"
#include "io/file_io.h"
#include "io/obj_io.h"

namespace bodyfit::cli {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

Result<MeasurementValues> readMeasurements(const std::string& path) {
  BODYFIT_ASSIGN_OR_RETURN(std::string text, io::readTextFile(path));
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object())
    return Status(ErrorCode::kInvalidArgument, path + " is not a JSON object {name: value}");
  MeasurementValues values;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (!it->is_number())
      return Status(ErrorCode::kInvalidArgument,
                    path + ": '" + it.key() + "' must be a number (mm; body_mass in kg)");
    values[it.key()] = it->get<double>();
  }
  return values;
}

namespace {

// `rig` null for a model without one: then no "joints" entry.
ordered_json reportJson(const Estimate& e, const Rig* rig = nullptr) {
  ordered_json r;
  r["requested"] = e.requested;
  r["achieved"] = e.achieved;
  ordered_json predicted = ordered_json::object();
  for (const auto& [name, p] : e.predicted) predicted[name] = {{"mean", p.mean}, {"sd", p.sd}};
  r["predicted"] = predicted;
  r["timings_ms"] = {{"linear", e.timings.linearMs},
                     {"pca", e.timings.pcaMs},
                     {"full", e.timings.fullMs},
                     {"measure", e.timings.measureMs},
                     {"prepare", e.timings.prepareMs}};
  r["iterations"] = {{"pca", e.pcaIterations}, {"full", e.refineIterations}};
  r["converged"] = e.converged;
  r["warnings"] = e.warnings;
  if (rig && e.joints.size() == 3 * rig->boneCount()) {
    ordered_json joints = ordered_json::object();  // bone → [x, y, z] mm, the skeleton's order
    for (std::size_t b = 0; b < rig->boneCount(); ++b)
      joints[rig->boneNames[b]] = {e.joints[3 * b], e.joints[3 * b + 1], e.joints[3 * b + 2]};
    r["joints_mm"] = joints;
  }
  return r;
}

// A CSV of subjects: a header of measurement names (an optional first column "id"), one row each.
struct Batch {
  std::vector<std::string> ids;
  std::vector<MeasurementValues> rows;
};

Result<Batch> readBatch(const std::string& path) {
  BODYFIT_ASSIGN_OR_RETURN(std::string text, io::readTextFile(path));
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> header;
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream row(s);
    while (std::getline(row, cell, ',')) {
      cell.erase(std::remove(cell.begin(), cell.end(), '\r'), cell.end());
      cells.push_back(cell);
    }
    return cells;
  };
  Batch batch;
  for (int lineNo = 1; std::getline(in, line); ++lineNo) {
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> cells = split(line);
    if (header.empty()) {
      header = cells;
      continue;
    }
    if (cells.size() != header.size())
      return Status(ErrorCode::kInvalidArgument, path + ": line " + std::to_string(lineNo) +
                                                     " has " + std::to_string(cells.size()) +
                                                     " cells, the header " +
                                                     std::to_string(header.size()));
    MeasurementValues values;
    std::string id = std::to_string(batch.rows.size() + 1);
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (header[c] == "id") {
        id = cells[c];
        continue;
      }
      if (cells[c].empty()) continue;  // left out: predicted
      char* end = nullptr;
      const double v = std::strtod(cells[c].c_str(), &end);
      if (*end != '\0')
        return Status(ErrorCode::kInvalidArgument, path + ": line " + std::to_string(lineNo) +
                                                       ", column '" + header[c] + "': '" +
                                                       cells[c] + "' is not a number");
      values[header[c]] = v;
    }
    batch.ids.push_back(id);
    batch.rows.push_back(values);
  }
  if (batch.rows.empty()) return Status(ErrorCode::kInvalidArgument, path + " has no rows");
  return batch;
}

int runBatch(const Args& args, const Estimator& estimator, const EstimateOptions& options) {
  auto batch = readBatch(args.get("batch"));
  if (!batch.isOk()) return fail(args.command, batch.status());
  if (!args.has("out-dir"))
    return fail(args.command, Status(ErrorCode::kInvalidArgument, "--batch needs --out-dir DIR"));
  const fs::path dir = args.get("out-dir");
  std::error_code ec;
  fs::create_directories(dir, ec);
  const std::size_t n = batch.value().rows.size();
  std::vector<std::string> summary(n);
  std::atomic<std::size_t> next{0};
  std::atomic<int> failures{0};
  const std::vector<std::string> names = estimator.model().measurementNames();
  auto worker = [&] {
    for (std::size_t i = next++; i < n; i = next++) {
      const std::string& id = batch.value().ids[i];
      auto e = estimator.estimate(batch.value().rows[i], options);
      std::ostringstream row;
      row << id;
      if (!e.isOk()) {
        ++failures;
        row << ",error," << errorCodeName(e.status().code()) << ",\"" << e.status().message()
            << "\"";
        summary[i] = row.str();
        continue;
      }
      const Status written =
          io::writeObj((dir / (id + ".obj")).string(), e.value().mesh, "bodyfit estimate " + id);
      row << "," << (written.isOk() ? "ok" : "error") << "," << e.value().converged << ","
          << e.value().warnings.size();
      for (const std::string& name : names) row << "," << e.value().achieved.at(name);
      summary[i] = row.str();
    }
  };
  const unsigned threads = std::max(1u, std::min(2u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  std::ostringstream csv;
  csv << "id,status,converged,warnings";
  for (const std::string& name : names) csv << ",achieved_" << name;
  csv << "\n";
  for (const std::string& row : summary) csv << row << "\n";
  if (Status s = io::writeTextFile((dir / "summary.csv").string(), csv.str()); !s.isOk())
    return fail(args.command, s);
  std::printf("%zu bodies, %d failed: %s\n", n, failures.load(), (dir / "summary.csv").c_str());
  return failures ? 1 : 0;
}

}  // namespace

int runEstimate(const Args& args) {
  auto model = loadModel(args);
  if (!model.isOk()) return fail(args.command, model.status());
  EstimateOptions options;
  if (args.has("stages")) {
    auto stages = parseStages(args.get("stages"));
    if (!stages.isOk()) return fail(args.command, stages.status());
    options.stages = stages.value();
  }
  auto estimator = Estimator::create(model.value());
  if (!estimator.isOk()) return fail(args.command, estimator.status());
  if (args.has("batch")) return runBatch(args, estimator.value(), options);

  if (!args.has("measurements") || !args.has("out"))
    return fail(args.command, Status(ErrorCode::kInvalidArgument,
                                     "--measurements in.json and --out body.obj are required"));
  auto values = readMeasurements(args.get("measurements"));
  if (!values.isOk()) return fail(args.command, values.status());
  auto e = estimator.value().estimate(values.value(), options);
  if (!e.isOk()) return fail(args.command, e.status());
  if (Status s = writeMesh(args.get("out"), e.value().mesh, "bodyfit estimate"); !s.isOk())
    return fail(args.command, s);
  const std::string report = reportJson(e.value(), estimator.value().model().rig()).dump(2);
  if (args.has("report")) {
    if (Status s = io::writeTextFile(args.get("report"), report + "\n"); !s.isOk())
      return fail(args.command, s);
  } else {
    std::printf("%s\n", report.c_str());
  }
  for (const std::string& w : e.value().warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return 0;
}

}  // namespace bodyfit::cli
