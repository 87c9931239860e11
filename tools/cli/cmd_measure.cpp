// Subcommands of the measurement engine: find-landmarks (writes data/measurements.json) and
// measure (prints a body's measurements as JSON).
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bodyfit/measure.h"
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

static ordered_json point(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

int runMeasure(const Args& args) {
  if (args.positional.size() != 1)
    return fail(args.command,
                Status(ErrorCode::kInvalidArgument, "usage: bodyfit measure BODY.obj"));
  const std::string path = args.positional[0];
  auto body = io::readObj(path);
  if (!body.isOk()) return fail(args.command, body.status());
  auto basis = loadBasis(args);
  if (!basis.isOk()) return fail(args.command, basis.status());
  const Mesh& tmpl = basis.value().templateMesh();
  if (body.value().vertexCount() != tmpl.vertexCount() || body.value().indices != tmpl.indices)
    return fail(
        args.command,
        Status(ErrorCode::kInvalidArgument,
               path + " does not have the template's topology: it has " +
                   std::to_string(body.value().vertexCount()) + " vertices and " +
                   std::to_string(body.value().triangleCount()) + " triangles, the template " +
                   std::to_string(tmpl.vertexCount()) + " vertices and " +
                   std::to_string(tmpl.triangleCount()) + " triangles in the template's order"));
  auto set = loadDefinitions(args);
  if (!set.isOk()) return fail(args.command, set.status());
  auto measurer = Measurer::create(tmpl, set.value());
  if (!measurer.isOk()) return fail(args.command, measurer.status());
  const bool explain = args.has("explain");
  auto results = measurer.value().measureDetailed(body.value(), false, explain);
  if (!results.isOk()) return fail(args.command, results.status());
  ordered_json out;
  const auto& defs = measurer.value().definitions().measurements;
  for (std::size_t i = 0; i < defs.size(); ++i) {
    const MeasurementResult& r = results.value()[i];
    if (!explain) {
      out[defs[i].name] = r.value;
      continue;
    }
    ordered_json e = {{"value", r.value}, {"kind", measurementKindName(defs[i].kind)}};
    e["points"] = ordered_json::array();
    for (const Eigen::Vector3d& p : r.explain.points) e["points"].push_back(point(p));
    if (defs[i].kind == MeasurementKind::kGirth)
      e["plane"] = {{"origin", point(r.explain.planeOrigin)},
                    {"normal", point(r.explain.planeNormal)}};
    out[defs[i].name] = e;
  }
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace bodyfit::cli
