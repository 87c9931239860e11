// Subcommands of the shape model: train (a model from a folder of registered OBJ bodies) and
// model-info (what a model file holds, as JSON).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bodyfit/model.h"
#include "bodyfit/train.h"
#include "cli/commands.h"
#include "io/file_io.h"
#include "io/obj_io.h"

namespace bodyfit::cli {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {

Status invalid(const std::string& what) { return Status(ErrorCode::kInvalidArgument, what); }

std::string topologyText(const Mesh& mesh) {
  return std::to_string(mesh.vertexCount()) + " vertices and " +
         std::to_string(mesh.triangleCount()) + " triangles";
}

// The *.obj files of a folder, sorted by name (the body order of the model's test split ids).
Result<std::vector<fs::path>> objFiles(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status(ErrorCode::kIo, dir + " is not a folder");
  std::vector<fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (ext == ".obj" && e.is_regular_file(ec)) files.push_back(e.path());
  }
  if (ec) return Status(ErrorCode::kIo, "cannot list " + dir + ": " + ec.message());
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  if (files.empty()) return invalid(dir + " holds no .obj files");
  return files;
}

}  // namespace

Result<ShapeModel> readModel(const std::string& path) {
  BODYFIT_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, io::readFile(path));
  auto model = ShapeModel::fromBytes(bytes.data(), bytes.size());
  if (!model.isOk()) return Status(model.status().code(), path + ": " + model.status().message());
  return model;
}

Result<ShapeModel> loadModel(const Args& args) {
  if (!args.has("model"))
    return invalid("--model FILE is required (e.g. data/models/female.bfmodel)");
  return readModel(args.get("model"));
}

int runTrain(const Args& args) {
  if (!args.has("meshes") || !args.has("out"))
    return fail(args.command, invalid("usage: bodyfit train --meshes DIR --out model.bin"));
  TrainOptions options;
  auto components = integerOption(args, "components", 0);
  auto maxComponents = integerOption(args, "max-components", options.maxComponents);
  auto seed = integerOption(args, "seed", static_cast<long>(options.seed));
  auto testFraction = numberOption(args, "test-fraction", options.testFraction);
  auto density = numberOption(args, "density", 0);
  for (const Status* s : {&components.status(), &maxComponents.status(), &seed.status(),
                          &testFraction.status(), &density.status()})
    if (!s->isOk()) return fail(args.command, *s);
  if (components.value() < 0 || maxComponents.value() < 1 || seed.value() < 0)
    return fail(args.command,
                invalid("--components, --max-components and --seed must be positive"));
  options.components = static_cast<int>(components.value());
  options.maxComponents =
      static_cast<int>(components.value() > 0 ? components.value() : maxComponents.value());
  options.seed = static_cast<uint64_t>(seed.value());
  options.testFraction = testFraction.value();
  options.densityKgPerM3 = density.value();
  const std::string storage = args.get("basis-storage", "int16");
  if (storage != "int16" && storage != "float32")
    return fail(args.command, invalid("--basis-storage must be int16 or float32"));
  options.basisStorage = storage == "int16" ? BasisStorage::kInt16 : BasisStorage::kFloat32;

  auto files = objFiles(args.get("meshes"));
  if (!files.isOk()) return fail(args.command, files.status());
  std::vector<Mesh> bodies;
  for (const fs::path& path : files.value()) {
    auto mesh = io::readObj(path.string());
    if (!mesh.isOk()) return fail(args.command, mesh.status());
    if (!bodies.empty()) {
      const Mesh& first = bodies.front();
      if (mesh.value().vertexCount() != first.vertexCount() ||
          mesh.value().indices != first.indices)
        return fail(args.command,
                    invalid(path.string() + " does not have the template's topology: it has " +
                            topologyText(mesh.value()) + ", the template (" +
                            files.value().front().filename().string() + ") " + topologyText(first) +
                            " in the template's order"));
    }
    bodies.push_back(std::move(mesh).value());
    options.bodyIds.push_back(path.filename().string());
  }
  // The template: the first file's topology, which must be the body basis's when the basis is
  // available and the vertex counts agree (bodies made from it); another vertex count is a lab's
  // own template, measured with its own --definitions.
  if (auto basis = loadBasis(args); basis.isOk()) {
    const Mesh& tmpl = basis.value().templateMesh();
    if (bodies.front().vertexCount() == tmpl.vertexCount() &&
        bodies.front().indices != tmpl.indices)
      return fail(
          args.command,
          invalid(files.value().front().string() +
                  " has the body template's vertex count but other triangles (" +
                  topologyText(bodies.front()) + "; the template has " + topologyText(tmpl) + ")"));
  }
  auto set = loadDefinitions(args);
  if (!set.isOk()) return fail(args.command, set.status());

  // Provenance: what this command knows, plus the caller's --provenance JSON object.
  ordered_json provenance = ordered_json::object();
  if (args.has("provenance")) {
    auto text = io::readTextFile(args.get("provenance"));
    if (!text.isOk()) return fail(args.command, text.status());
    provenance = ordered_json::parse(text.value(), nullptr, false);
    if (provenance.is_discarded() || !provenance.is_object())
      return fail(args.command, invalid(args.get("provenance") + " is not a JSON object"));
  }
  provenance["tool"] = "bodyfit train";
  provenance["tool_version"] = toolVersion();
  provenance["meshes"] = {
      {"folder", fs::path(args.get("meshes")).lexically_normal().filename().string()},
      {"files", bodies.size()},
      {"first", options.bodyIds.front()},
      {"last", options.bodyIds.back()}};
  provenance["definitions"] = set.value().provenance;
  options.provenanceJson = provenance.dump();
  // The headline subset of docs/method.md §5 (issue 4), when these definitions have it.
  std::vector<std::string> headline = {"stature", "body_mass", "chest_circumference",
                                       "waist_circumference", "hip_circumference"};
  bool haveHeadline = true;
  for (const std::string& name : headline) {
    bool found = false;
    for (const MeasurementDefinition& d : set.value().measurements) found |= d.name == name;
    haveHeadline &= found;
  }
  if (haveHeadline) options.evaluationSubsets.push_back(headline);

  const Mesh templateMesh = bodies.front();
  auto trained = trainShapeModel(bodies, templateMesh, set.value(), options);
  if (!trained.isOk()) return fail(args.command, trained.status());
  const std::vector<uint8_t> bytes = trained.value().model.toBytes();
  const std::string out = args.get("out");
  if (Status s = io::writeFile(out, bytes); !s.isOk()) return fail(args.command, s);
  const std::string report = trained.value().report.toJson();
  if (args.has("report"))
    if (Status s = io::writeTextFile(args.get("report"), report + "\n"); !s.isOk())
      return fail(args.command, s);
  std::printf("%s\n", report.c_str());
  std::fprintf(stderr, "model: %s (%zu bytes, K = %zu components, N = %zu training bodies)\n",
               out.c_str(), bytes.size(), trained.value().model.components(),
               trained.value().model.trainingBodies());
  return 0;
}

// Rewrites a model file with another basis storage (default packed): the conversion of existing
// models to the packed format, deterministic (the same input and step give the same bytes).
int runPackModel(const Args& args) {
  if (!args.has("in") || !args.has("out"))
    return fail(args.command, invalid("usage: bodyfit pack-model --in MODEL --out MODEL "
                                      "[--basis-storage packed|int16|float32] [--step-mm S]"));
  const std::string storageName = args.get("basis-storage", "packed");
  BasisStorage storage = BasisStorage::kPacked;
  if (storageName == "int16")
    storage = BasisStorage::kInt16;
  else if (storageName == "float32")
    storage = BasisStorage::kFloat32;
  else if (storageName != "packed")
    return fail(args.command, invalid("--basis-storage must be packed, int16 or float32"));
  auto step = numberOption(args, "step-mm", kDefaultPackedStepMm);
  if (!step.isOk()) return fail(args.command, step.status());
  if (!(step.value() > 0 && step.value() <= 1))
    return fail(args.command, invalid("--step-mm must lie in (0, 1] mm per SD"));
  auto model = readModel(args.get("in"));
  if (!model.isOk()) return fail(args.command, model.status());
  auto packed = model.value().withBasisStorage(storage, step.value());
  if (!packed.isOk()) return fail(args.command, packed.status());
  const std::vector<uint8_t> bytes = packed.value().toBytes();
  if (Status s = io::writeFile(args.get("out"), bytes); !s.isOk()) return fail(args.command, s);
  std::fprintf(stderr, "pack-model: %s (%zu bytes, %s basis)\n", args.get("out").c_str(),
               bytes.size(), storageName.c_str());
  return 0;
}

int runModelInfo(const Args& args) {
  if (!args.has("model"))
    return fail(args.command, invalid("usage: bodyfit model-info --model FILE"));
  const std::string path = args.get("model");
  auto bytes = io::readFile(path);
  if (!bytes.isOk()) return fail(args.command, bytes.status());
  auto loaded = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
  if (!loaded.isOk())
    return fail(args.command,
                Status(loaded.status().code(), path + ": " + loaded.status().message()));
  const ShapeModel& model = loaded.value();
  const std::size_t k = model.components(), m = model.measurementCount();

  ordered_json info;
  info["format_version"] = kShapeModelVersion;
  info["bytes"] = bytes.value().size();
  info["vertices"] = model.vertexCount();
  info["faces"] = model.triangleCount();
  info["components"] = k;
  info["training_bodies"] = model.trainingBodies();
  info["explained_variance"] =
      std::vector<double>(model.explainedVariance().data(),
                          model.explainedVariance().data() + model.explainedVariance().size());
  info["cumulative_explained_variance"] = model.explainedVariance().sum();
  info["basis_storage"] = model.basisStorage() == BasisStorage::kPacked  ? "packed"
                          : model.basisStorage() == BasisStorage::kInt16 ? "int16"
                                                                         : "float32";
  info["density_kg_m3"] = model.densityKgPerM3();
  info["ridge_lambda"] = model.ridgeLambda();
  ordered_json units = ordered_json::object();
  for (const MeasurementDefinition& d : model.definitions().measurements)
    units[d.name] = d.kind == MeasurementKind::kVolume ? "kg" : "mm";
  info["measurements"] = {{"names", model.measurementNames()},
                          {"units", units},
                          {"definitions", ordered_json::parse(model.definitions().toJson())}};
  // The training population's measurements: the P block of the joint Gaussian of (W, P).
  ordered_json mean = ordered_json::array(), covariance = ordered_json::array();
  for (std::size_t i = 0; i < m; ++i) {
    mean.push_back(model.jointMean()[static_cast<Eigen::Index>(k + i)]);
    ordered_json row = ordered_json::array();
    for (std::size_t j = 0; j < m; ++j)
      row.push_back(model.jointCovariance()(static_cast<Eigen::Index>(k + i),
                                            static_cast<Eigen::Index>(k + j)));
    covariance.push_back(row);
  }
  info["population"] = {
      {"names", model.measurementNames()}, {"mean", mean}, {"covariance", covariance}};
  info["test_split"] = {{"count", model.testIds().size()}, {"ids", model.testIds()}};
  info["provenance"] = ordered_json::parse(model.provenanceJson(), nullptr, false);
  std::printf("%s\n", info.dump(2, ' ', false, ordered_json::error_handler_t::replace).c_str());
  return 0;
}

}  // namespace bodyfit::cli
