// Subcommands of the measurement engine: find-landmarks (writes data/measurements.json) and
// measure (prints a body's measurements as JSON).
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bodyfit/measure.h"
#include "bodyfit/model.h"
#include "cli/commands.h"
#include "io/file_io.h"
#include "io/obj_io.h"
#include "landmarks/find_landmarks.h"
#include "makehuman/makehuman_import.h"

namespace bodyfit::cli {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

std::string defaultDefinitionsPath() {
  return (fs::path(defaultBasisPath()).parent_path() / "measurements.json").string();
}

Result<MeasurementSet> loadDefinitions(const Args& args) {
  const std::string path = args.get("definitions", defaultDefinitionsPath());
  BODYFIT_ASSIGN_OR_RETURN(std::string text, io::readTextFile(path));
  auto set = MeasurementSet::fromJson(text);
  if (!set.isOk()) return Status(set.status().code(), path + ": " + set.status().message());
  return set;
}

int runFindLandmarks(const Args& args) {
  auto basis = loadBasis(args);
  if (!basis.isOk()) return fail(args.command, basis.status());
  auto set =
      landmarks::findDefinitions(basis.value(), args.get("package", makehuman::kDefaultPackageDir));
  if (!set.isOk()) return fail(args.command, set.status());
  // Check the definitions measure the template before writing them.
  auto measurer = Measurer::create(basis.value().templateMesh(), set.value());
  if (!measurer.isOk()) return fail(args.command, measurer.status());
  auto values = measurer.value().measure(basis.value().alignedTemplate());
  if (!values.isOk()) return fail(args.command, values.status());
  const std::string out = args.get("out", "data/measurements.json");
  if (Status s = io::writeTextFile(out, set.value().toJson()); !s.isOk())
    return fail(args.command, s);
  std::printf("%s: %zu landmarks, %zu measurements, %zu arm vertices\n", out.c_str(),
              set.value().landmarks.size(), set.value().measurements.size(),
              set.value().armVertices.size());
  return 0;
}

namespace {

ordered_json point(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

// What a body is measured against: a template and its measurement definitions.
struct MeasuringTemplate {
  Mesh mesh;
  MeasurementSet definitions;
  std::string what;  // "the template", "the model's mean body", for messages
};

// With --model the model's mean body and definitions (its calibrated density, as its estimates
// were measured); else the basis's template and the --definitions file.
Result<MeasuringTemplate> measuringTemplate(const Args& args) {
  if (args.has("model")) {
    if (args.has("definitions") || args.has("basis"))
      return Status(ErrorCode::kInvalidArgument,
                    "--model brings its own template and definitions: give --model, or "
                    "--definitions and --basis, not both");
    BODYFIT_ASSIGN_OR_RETURN(ShapeModel model, loadModel(args));
    return MeasuringTemplate{model.meanMesh(), model.definitions(), "the model's mean body"};
  }
  BODYFIT_ASSIGN_OR_RETURN(BodyBasis basis, loadBasis(args));
  BODYFIT_ASSIGN_OR_RETURN(MeasurementSet definitions, loadDefinitions(args));
  return MeasuringTemplate{basis.templateMesh(), std::move(definitions), "the template"};
}

Status checkTopology(const std::string& path, const Mesh& body, const MeasuringTemplate& tmpl) {
  const Mesh& t = tmpl.mesh;
  if (body.vertexCount() == t.vertexCount() && body.indices == t.indices) return Status::ok();
  return Status(ErrorCode::kInvalidArgument,
                path + " does not have " + tmpl.what + "'s topology: it has " +
                    std::to_string(body.vertexCount()) + " vertices and " +
                    std::to_string(body.triangleCount()) + " triangles, " + tmpl.what + " " +
                    std::to_string(t.vertexCount()) + " vertices and " +
                    std::to_string(t.triangleCount()) + " triangles in " + tmpl.what + "'s order");
}

ordered_json explained(const MeasurementDefinition& d, const MeasurementResult& r) {
  ordered_json e = {{"value", r.value}, {"kind", measurementKindName(d.kind)}};
  e["points"] = ordered_json::array();
  for (const Eigen::Vector3d& p : r.explain.points) e["points"].push_back(point(p));
  if (d.kind == MeasurementKind::kGirth)
    e["plane"] = {{"origin", point(r.explain.planeOrigin)},
                  {"normal", point(r.explain.planeNormal)}};
  return e;
}

}  // namespace

int runMeasure(const Args& args) {
  if (args.positional.size() != 1)
    return fail(args.command,
                Status(ErrorCode::kInvalidArgument, "usage: bodyfit measure BODY.obj"));
  const std::string path = args.positional[0];
  auto body = io::readObj(path);
  if (!body.isOk()) return fail(args.command, body.status());
  auto tmpl = measuringTemplate(args);
  if (!tmpl.isOk()) return fail(args.command, tmpl.status());
  if (Status s = checkTopology(path, body.value(), tmpl.value()); !s.isOk())
    return fail(args.command, s);
  auto measurer = Measurer::create(tmpl.value().mesh, tmpl.value().definitions);
  if (!measurer.isOk()) return fail(args.command, measurer.status());
  const bool explain = args.has("explain");
  auto results = measurer.value().measureDetailed(body.value(), false, explain);
  if (!results.isOk()) return fail(args.command, results.status());
  ordered_json out;
  const auto& defs = measurer.value().definitions().measurements;
  for (std::size_t i = 0; i < defs.size(); ++i) {
    const MeasurementResult& r = results.value()[i];
    out[defs[i].name] = explain ? explained(defs[i], r) : ordered_json(r.value);
  }
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace bodyfit::cli
