// libFuzzer target for the shape-model loader, ShapeModel::fromBytes (and fromPrefix): model files
// come from anywhere (a download, a user's file), so no input may crash it, read out of bounds,
// hang or allocate without bound. Built and run outside the CMake build by run_fuzz.sh, with
// FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION (the loader then skips the checksum, so mutations reach
// the parser instead of all stopping at the checksum). The corpus it keeps is a regression test
// in the normal build (tests/core/model_fuzz_corpus_test.cpp).
//
// Besides "no crash", two properties: every failure is a typed ModelFormat / ModelVersion error
// with a message, and every model it accepts survives its own round trip byte for byte.
//
// With BODYFIT_FUZZ_SEED_MAIN this file is instead a small program that writes the seed inputs:
// valid models of a 14-vertex prism, so the fuzzer starts past the magic and the checksum.
#include <cstdint>
#include <cstdio>
#include <vector>

#include "bodyfit/model.h"
#include "bodyfit/rig.h"

#ifndef BODYFIT_FUZZ_SEED_MAIN

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace bodyfit;
  // The progressive loader reads the same bytes as a prefix: typed errors only, never a crash.
  auto prefix = ShapeModel::fromPrefix(data, size);
  if (!prefix.isOk() && (prefix.status().code() != ErrorCode::kModelFormat &&
                         prefix.status().code() != ErrorCode::kModelVersion))
    __builtin_trap();
  auto model = ShapeModel::fromBytes(data, size);
  if (!model.isOk()) {
    const ErrorCode code = model.status().code();
    if ((code != ErrorCode::kModelFormat && code != ErrorCode::kModelVersion) ||
        model.status().message().empty())
      __builtin_trap();
    return 0;
  }
  const ShapeModel& m = model.value();
  const std::vector<uint8_t> bytes = m.toBytes();
  auto again = ShapeModel::fromBytes(bytes.data(), bytes.size());
  if (!again.isOk() || again.value().toBytes() != bytes) __builtin_trap();
  // The maps every caller uses, on whatever the accepted file holds.
  const Mesh mean = m.reconstruct(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(m.components())));
  const Eigen::VectorXd w = m.project(mean);
  const Eigen::VectorXd r =
      m.regress(m.jointMean().tail(static_cast<Eigen::Index>(m.measurementCount())));
  if (w.size() != r.size()) __builtin_trap();
  return 0;
}

#else  // BODYFIT_FUZZ_SEED_MAIN

#include <random>
#include <string>

#include "bodyfit/train.h"
#include "core/test_meshes.h"

namespace {

using namespace bodyfit;

// The same kind of tiny model as tests/core/model_test.cpp's prism model.
MeasurementSet prismDefinitions(const Mesh& prism) {
  MeasurementSet set;
  set.vertexCount = static_cast<uint32_t>(prism.vertexCount());
  std::vector<uint32_t> all(prism.vertexCount());
  for (uint32_t v = 0; v < all.size(); ++v) all[v] = v;
  set.landmarks.push_back({"centre", all, std::vector<double>(all.size(), 1.0 / all.size()), ""});
  set.landmarks.push_back({"top", {static_cast<uint32_t>(prism.vertexCount() - 1)}, {1.0}, ""});
  set.landmarks.push_back({"rim_a", {0}, {1.0}, ""});
  set.landmarks.push_back({"rim_b", {3}, {1.0}, ""});
  MeasurementDefinition girth;
  girth.name = "girth", girth.kind = MeasurementKind::kGirth, girth.reference = "centre";
  girth.plane.origin = "centre";
  set.measurements.push_back(girth);
  MeasurementDefinition height;
  height.name = "height", height.kind = MeasurementKind::kHeight, height.a = "top";
  set.measurements.push_back(height);
  MeasurementDefinition width;
  width.name = "width", width.kind = MeasurementKind::kEuclidean, width.a = "rim_a";
  width.b = "rim_b";
  set.measurements.push_back(width);
  MeasurementDefinition mass;
  mass.name = "mass", mass.kind = MeasurementKind::kVolume, mass.densityKgPerM3 = 1000;
  set.measurements.push_back(mass);
  set.provenance = "fuzz seed prisms";
  return set;
}

}  // namespace

// A two-bone rig for the seed: taps in descending order (the writer sorts them), skin on both.
bodyfit::Rig seedRig(std::size_t vertices) {
  bodyfit::Rig rig;
  rig.boneNames = {"hips", "spine"};
  rig.parents = {-1, 0};
  rig.taps = 2;
  rig.tapVertices = {3, 1, 2, 0};
  rig.tapWeights = {0.5f, 0.5f, 0.25f, 0.75f};
  for (std::size_t v = 0; v < vertices; ++v) {
    rig.skinJoints.insert(rig.skinJoints.end(), {0, 1, 0, 0});
    rig.skinWeights.insert(rig.skinWeights.end(), {static_cast<uint8_t>(128 + v % 100),
                                                   static_cast<uint8_t>(127 - v % 100), 0, 0});
  }
  return rig;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const Mesh tmpl = testing::cylinder(100, 300, 6);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> radius(80, 120), height(250, 350), noise(-3, 3);
  std::vector<Mesh> bodies;
  for (int i = 0; i < 12; ++i) {
    const double r = radius(rng), h = height(rng);
    Mesh body = testing::cylinder(r, h, 6);
    for (std::size_t v = 0; v < body.vertexCount(); ++v)
      body.setVertex(v, body.vertex(v) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    bodies.push_back(std::move(body));
  }
  for (BasisStorage storage :
       {BasisStorage::kInt16, BasisStorage::kFloat32, BasisStorage::kPacked}) {
    TrainOptions options;
    options.maxComponents = 3;
    options.testFraction = 0.2;
    options.basisStorage = storage;
    options.provenanceJson = R"({"source": "bodyfit fuzz seed", "licence": "CC0-1.0"})";
    auto trained = trainShapeModel(bodies, tmpl, prismDefinitions(tmpl), options);
    if (!trained.isOk()) {
      std::fprintf(stderr, "%s\n", trained.status().toString().c_str());
      return 1;
    }
    ShapeModel model = std::move(trained).value().model;
    if (storage == BasisStorage::kPacked) {  // with a rig, so its section is fuzzed too
      auto rigged = model.withRig(seedRig(model.vertexCount()));
      if (!rigged.isOk()) {
        std::fprintf(stderr, "%s\n", rigged.status().toString().c_str());
        return 1;
      }
      model = std::move(rigged).value();
    }
    const std::vector<uint8_t> bytes = model.toBytes();
    const std::string path = std::string(argv[1]) + "/prism_" +
                             (storage == BasisStorage::kInt16    ? "int16"
                              : storage == BasisStorage::kPacked ? "packed"
                                                                 : "float32") +
                             ".bfmodel";
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fclose(f)) {
      std::fprintf(stderr, "cannot write %s\n", path.c_str());
      return 1;
    }
    std::printf("%s: %zu bytes\n", path.c_str(), bytes.size());
  }
  return 0;
}

#endif  // BODYFIT_FUZZ_SEED_MAIN
