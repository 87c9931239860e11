// The shape model: training on generated bodies, the file format's round trip and every corruption
// class, and the train / model-info CLI.
#include "bodyfit/model.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "bodyfit/estimate.h"
#include "bodyfit/mesh_codec.h"
#include "bodyfit/train.h"
#include "core/basis_fixture.h"
#include "core/cli_run.h"
#include "core/model_parts.h"
#include "core/test_meshes.h"
#include "io/file_io.h"
#include "io/obj_io.h"

namespace bodyfit {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// --- a tiny model: hexagonal prisms of random radius, height and vertex noise. Fast enough to
// corrupt at every byte offset; the fuzzer's seeds are built the same way (tests/fuzz).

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
  width.name = "width", width.kind = MeasurementKind::kEuclidean, width.a = "rim_a",
  width.b = "rim_b";
  set.measurements.push_back(width);
  MeasurementDefinition mass;
  mass.name = "mass", mass.kind = MeasurementKind::kVolume, mass.densityKgPerM3 = 1000;
  set.measurements.push_back(mass);
  set.provenance = "model_test prisms";
  return set;
}

std::vector<Mesh> prismBodies(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> radius(80, 120), height(250, 350), noise(-3, 3);
  std::vector<Mesh> bodies;
  for (int i = 0; i < count; ++i) {
    const double r = radius(rng), h = height(rng);
    Mesh body = testing::cylinder(r, h, 6);
    for (std::size_t v = 0; v < body.vertexCount(); ++v)
      body.setVertex(v, body.vertex(v) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    bodies.push_back(std::move(body));
  }
  return bodies;
}

TrainedModel prismModel(BasisStorage storage = BasisStorage::kInt16) {
  const Mesh tmpl = testing::cylinder(100, 300, 6);
  TrainOptions options;
  options.maxComponents = 6;
  options.testFraction = 0.2;
  options.seed = 7;
  options.basisStorage = storage;
  options.provenanceJson = R"({"source": "model_test prisms", "licence": "CC0-1.0"})";
  auto trained = trainShapeModel(prismBodies(20, 3), tmpl, prismDefinitions(tmpl), options);
  EXPECT_TRUE(trained.isOk()) << trained.status().toString();
  if (!trained.isOk()) std::abort();
  return std::move(trained).value();
}

// A model file split into its header and data section, and joined again with fresh checksums
// (the header's, each array's and each basis chunk's, and the file's): lets a test change one
// field and still get past the checksums.
struct ModelFile {
  uint32_t version = 0;
  ordered_json header;
  std::vector<uint8_t> data;  // the array section (after the header checksum, before the file's)

  static ModelFile split(const std::vector<uint8_t>& bytes) {
    ModelFile f;
    uint32_t h = 0;
    std::memcpy(&f.version, bytes.data() + 8, 4);
    std::memcpy(&h, bytes.data() + 12, 4);
    f.header = ordered_json::parse(bytes.begin() + 16, bytes.begin() + 16 + h);
    const std::size_t start = (16 + h + 3) / 4 * 4 + 4;
    f.data.assign(bytes.begin() + static_cast<long>(start), bytes.end() - 4);
    return f;
  }
  std::vector<uint8_t> join() const {
    ordered_json fresh = header;
    for (auto& a : fresh["arrays"]) {
      const std::size_t offset = a["offset"].get<std::size_t>(), n = a["bytes"].get<std::size_t>();
      if (offset + n > data.size()) continue;  // a test of the table itself
      a["fnv1a32"] = fnv1a32(data.data() + offset, n);
      if (!a.contains("chunks")) continue;
      std::size_t at = offset;
      for (auto& c : a["chunks"]) {
        const std::size_t cn = c["bytes"].get<std::size_t>();
        if (at + cn > data.size()) break;
        c["fnv1a32"] = fnv1a32(data.data() + at, cn);
        at += cn;
      }
    }
    const std::string text = fresh.dump();
    std::vector<uint8_t> out = {'B', 'F', 'M', 'O', 'D', 'E', 'L', 0};
    const uint32_t h = static_cast<uint32_t>(text.size());
    auto put32 = [&](uint32_t x) {
      out.insert(out.end(), reinterpret_cast<const uint8_t*>(&x),
                 reinterpret_cast<const uint8_t*>(&x) + 4);
    };
    put32(version);
    put32(h);
    out.insert(out.end(), text.begin(), text.end());
    while (out.size() % 4) out.push_back(0);
    put32(fnv1a32(out.data(), out.size()));
    out.insert(out.end(), data.begin(), data.end());
    put32(fnv1a32(out.data(), out.size()));
    return out;
  }
  // Byte offset of an array in `data`.
  std::size_t offsetOf(const std::string& name) const {
    for (const auto& a : header["arrays"])
      if (a["name"] == name) return a["offset"].get<std::size_t>();
    ADD_FAILURE() << "no array " << name;
    return 0;
  }
};

Status load(const std::vector<uint8_t>& bytes) {
  return ShapeModel::fromBytes(bytes.data(), bytes.size()).status();
}

void expectError(const std::vector<uint8_t>& bytes, ErrorCode code, const std::string& part) {
  const Status s = load(bytes);
  EXPECT_EQ(s.code(), code) << s.toString();
  EXPECT_TRUE(contains(s.message(), part)) << "'" << part << "' not in: " << s.toString();
}

TEST(ModelFile, RoundTripIsByteIdenticalAndTrainingIsDeterministic) {
  for (BasisStorage storage :
       {BasisStorage::kInt16, BasisStorage::kFloat32, BasisStorage::kPacked}) {
    const TrainedModel trained = prismModel(storage);
    const std::vector<uint8_t> bytes = trained.model.toBytes();
    auto loaded = ShapeModel::fromBytes(bytes.data(), bytes.size());
    ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
    EXPECT_EQ(loaded.value().toBytes(), bytes);
    EXPECT_EQ(prismModel(storage).model.toBytes(), bytes) << "same inputs, other bytes";
    const ShapeModel& m = loaded.value();
    EXPECT_EQ(m.basisStorage(), storage);
    EXPECT_EQ(m.vertexCount(), 14u);
    EXPECT_EQ(m.triangleCount(), 24u);
    EXPECT_EQ(m.components(), trained.model.components());
    EXPECT_EQ(m.measurementNames(), (std::vector<std::string>{"girth", "height", "width", "mass"}));
    EXPECT_EQ(m.trainingBodies(), 16u);
    EXPECT_EQ(m.testIndices().size(), 4u);
    EXPECT_EQ(m.basis(), trained.model.basis());
    EXPECT_EQ(m.jointCovariance(), trained.model.jointCovariance());
    EXPECT_EQ(m.regression(), trained.model.regression());
    EXPECT_EQ(m.definitions().toJson(), trained.model.definitions().toJson());
    EXPECT_DOUBLE_EQ(m.densityKgPerM3(), 1000);
    const auto provenance = ordered_json::parse(m.provenanceJson());
    EXPECT_EQ(provenance["licence"], "CC0-1.0");
    EXPECT_EQ(provenance["training"]["seed"], 7);
    std::printf("prism model (%s basis): %zu bytes, K = %zu\n",
                storage == BasisStorage::kInt16    ? "int16"
                : storage == BasisStorage::kPacked ? "packed"
                                                   : "float32",
                bytes.size(), m.components());
  }
}

TEST(ModelFile, EveryTruncationIsATruncatedModelFormatError) {
  const std::vector<uint8_t> bytes = prismModel().model.toBytes();
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const Status s = ShapeModel::fromBytes(bytes.data(), n).status();
    ASSERT_EQ(s.code(), ErrorCode::kModelFormat) << "at " << n << ": " << s.toString();
    ASSERT_TRUE(contains(s.message(), "truncated")) << "at " << n << ": " << s.toString();
  }
  EXPECT_EQ(ShapeModel::fromBytes(nullptr, 0).status().code(), ErrorCode::kModelFormat);
  std::vector<uint8_t> longer = bytes;
  longer.insert(longer.end() - 4, {0, 0, 0, 0});
  expectError(longer, ErrorCode::kModelFormat, "unexpected bytes");
}

TEST(ModelFile, MagicVersionAndChecksum) {
  const std::vector<uint8_t> bytes = prismModel().model.toBytes();
  std::vector<uint8_t> bad = bytes;
  bad[1] = 'X';
  expectError(bad, ErrorCode::kModelFormat, "magic");
  const std::vector<uint8_t> basis = {'B', 'F', 'B', 'A', 'S', 'I', 'S', 0, 1, 0, 0, 0,
                                      0,   0,   0,   0,   0,   0,   0,   0, 0, 0, 0, 0};
  expectError(basis, ErrorCode::kModelFormat, "magic");
  ModelFile f = ModelFile::split(bytes);
  f.version = kShapeModelVersion + 1;
  expectError(f.join(), ErrorCode::kModelVersion, "version 3");
  f.version = 0;
  expectError(f.join(), ErrorCode::kModelVersion, "version 0");

  // A flipped bit anywhere in the arrays, or in the header's text, is a checksum mismatch.
  const ModelFile good = ModelFile::split(bytes);
  const std::size_t dataStart = bytes.size() - 4 - good.data.size() - 4;  // header checksum
  int flips = 0;
  for (std::size_t i = dataStart; i < bytes.size() - 4; i += 7, ++flips) {
    bad = bytes;
    bad[i] ^= 0x10;
    ASSERT_NO_FATAL_FAILURE(expectError(bad, ErrorCode::kModelFormat, "checksum"));
  }
  const std::string header(bytes.begin() + 16, bytes.begin() + static_cast<long>(dataStart));
  const std::size_t licence = header.find("CC0-1.0");
  ASSERT_NE(licence, std::string::npos);
  bad = bytes;
  bad[16 + licence] = 'D';  // "DC0-1.0": still valid JSON, another file
  expectError(bad, ErrorCode::kModelFormat, "checksum");
  bad = bytes;
  bad[16 + header.find("\"components\"")] = '[';  // no longer JSON
  expectError(bad, ErrorCode::kModelFormat, "checksum");
  bad = bytes;
  bad.back() ^= 1;
  expectError(bad, ErrorCode::kModelFormat, "checksum");
  // Every single-byte change anywhere: an error, never a crash or a silently different model.
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    bad = bytes;
    bad[i] ^= 0x01;
    const Status s = load(bad);
    ASSERT_FALSE(s.isOk()) << "byte " << i;
    ASSERT_TRUE(s.code() == ErrorCode::kModelFormat || s.code() == ErrorCode::kModelVersion)
        << "byte " << i << ": " << s.toString();
  }
  std::printf("%d array flips, %zu single-byte changes: all rejected\n", flips, bytes.size());
}

TEST(ModelFile, NonFiniteValuesNameTheirArray) {
  for (BasisStorage storage : {BasisStorage::kInt16, BasisStorage::kFloat32}) {
    const std::vector<uint8_t> bytes = prismModel(storage).model.toBytes();
    std::vector<std::pair<std::string, int>> arrays = {{"mean", 4},
                                                       {"variances", 8},
                                                       {"joint_mean", 8},
                                                       {"joint_covariance", 8},
                                                       {"regression", 8}};
    arrays.push_back({storage == BasisStorage::kInt16 ? "basis_scale" : "basis", 4});
    for (const auto& [name, size] : arrays) {
      for (double bad : {std::nan(""), HUGE_VAL}) {
        ModelFile f = ModelFile::split(bytes);
        const std::size_t at = f.offsetOf(name) + static_cast<std::size_t>(size);  // element 1
        if (size == 4) {
          const float x = static_cast<float>(bad);
          std::memcpy(f.data.data() + at, &x, 4);
        } else {
          std::memcpy(f.data.data() + at, &bad, 8);
        }
        expectError(f.join(), ErrorCode::kModelFormat, "array '" + name + "'");
        expectError(f.join(), ErrorCode::kModelFormat, "non-finite");
      }
    }
  }
}

TEST(ModelFile, HeaderFieldsThatDisagreeWithTheArraysAreNamed) {
  const std::vector<uint8_t> bytes = prismModel().model.toBytes();
  const ModelFile good = ModelFile::split(bytes);
  auto with = [&](auto change) {
    ModelFile f = good;
    change(f);
    return f.join();
  };
  EXPECT_TRUE(load(good.join()).isOk());
  // V, K, M that disagree with the arrays' shapes.
  expectError(with([](ModelFile& f) { f.header["template"]["vertices"] = 15; }),
              ErrorCode::kModelFormat, "array 'mean' has shape [14, 3], expected [15, 3]");
  expectError(with([](ModelFile& f) { f.header["template"]["triangles"] = 23; }),
              ErrorCode::kModelFormat, "array 'faces' has shape [24, 3], expected [23, 3]");
  expectError(with([](ModelFile& f) {
                f.header["components"] = f.header["components"].get<int>() + 1;
                f.header["explained_variance"].push_back(0.0);
              }),
              ErrorCode::kModelFormat, "array 'basis' has shape");
  expectError(with([](ModelFile& f) { f.header["components"] = 99; }), ErrorCode::kModelFormat,
              "explained_variance has");
  expectError(with([](ModelFile& f) { f.header["measurement_names"].push_back("extra"); }),
              ErrorCode::kModelFormat, "array 'joint_mean' has shape");
  // The table itself.
  expectError(with([](ModelFile& f) { f.header["arrays"][4]["dtype"] = "f16"; }),
              ErrorCode::kModelFormat, "unknown dtype 'f16'");
  expectError(with([](ModelFile& f) { f.header["arrays"][1]["dtype"] = "u32"; }),
              ErrorCode::kModelFormat, "array 'mean' has dtype u32, expected f32");
  expectError(with([](ModelFile& f) {
                f.header["arrays"][2]["shape"] = {3, 41};
              }),
              ErrorCode::kModelFormat, "disagree with its shape");
  expectError(with([](ModelFile& f) { f.header["arrays"][0]["name"] = "triangles"; }),
              ErrorCode::kModelFormat, "unknown array 'triangles'");
  expectError(with([](ModelFile& f) { f.header["arrays"].erase(f.header["arrays"].size() - 1); }),
              ErrorCode::kModelFormat, "unexpected bytes");
  expectError(with([](ModelFile& f) { f.header["arrays"][1]["offset"] = 4; }),
              ErrorCode::kModelFormat, "offset 4");
  // Other fields.
  expectError(with([](ModelFile& f) { f.header.erase("provenance"); }), ErrorCode::kModelFormat,
              "lacks the field 'provenance'");
  expectError(with([](ModelFile& f) { f.header["density_kg_m3"] = "heavy"; }),
              ErrorCode::kModelFormat, "'density_kg_m3' must be a finite number");
  expectError(with([](ModelFile& f) { f.header["components"] = -1; }), ErrorCode::kModelFormat,
              "'components' must be an integer");
  expectError(with([](ModelFile& f) { f.header["measurement_names"][0] = "hip"; }),
              ErrorCode::kModelFormat, "measurement_names disagree");
  expectError(with([](ModelFile& f) { f.header["definitions"]["vertex_count"] = 100000000; }),
              ErrorCode::kModelFormat, "definitions are for 100000000 vertices");
  expectError(with([](ModelFile& f) { f.header["definitions"]["measurements"][0]["kind"] = "x"; }),
              ErrorCode::kModelFormat, "unknown kind 'x'");
  expectError(with([](ModelFile& f) { f.header["definitions"]["version"] = 9; }),
              ErrorCode::kModelVersion, "measurement definitions: version 9");
  expectError(with([](ModelFile& f) { f.header["units"] = "inch"; }), ErrorCode::kModelFormat,
              "units are 'inch'");
  // Values the arrays may not hold.
  expectError(with([](ModelFile& f) {
                const uint32_t big = 14;
                std::memcpy(f.data.data() + f.offsetOf("faces") + 8, &big, 4);
              }),
              ErrorCode::kModelFormat, "array 'faces' has vertex index 14");
  expectError(with([](ModelFile& f) {
                const float zero = 0;
                std::memcpy(f.data.data() + f.offsetOf("basis_scale"), &zero, 4);
              }),
              ErrorCode::kModelFormat, "'basis_scale' must be positive");
  // A header nested absurdly deep is refused before anything recurses over it.
  expectError(with([](ModelFile& f) {
                ordered_json deep = 1;
                for (int i = 0; i < 100; ++i) deep = ordered_json::array({deep});
                f.header["provenance"]["deep"] = deep;
              }),
              ErrorCode::kModelFormat, "nests too deep");
}

// The packed storage's encoded arrays and chunks: each way they can be wrong is a ModelFormat
// error naming the array (or chunk) and what is allowed.
TEST(ModelFile, PackedArraysAndChunksAreChecked) {
  const std::vector<uint8_t> bytes = prismModel(BasisStorage::kPacked).model.toBytes();
  const ModelFile good = ModelFile::split(bytes);
  ASSERT_TRUE(load(good.join()).isOk()) << load(good.join()).toString();
  auto with = [&](auto change) {
    ModelFile f = good;
    change(f);
    return f.join();
  };
  auto basis = [](ModelFile& f) -> ordered_json& { return f.header["arrays"].back(); };
  expectError(with([](ModelFile& f) { f.header["arrays"][0]["encoding"]["codec"] = "zstd"; }),
              ErrorCode::kModelFormat, "array 'faces' has codec 'zstd'");
  expectError(with([](ModelFile& f) { f.header["arrays"][2]["encoding"]["stride"] = 6; }),
              ErrorCode::kModelFormat, "stride 6 must be a multiple of 4");
  // The index codec codes triangles only: the mean's vertices are not for it.
  expectError(with([](ModelFile& f) {
                f.header["arrays"][2]["encoding"] = {{"codec", "meshopt-index-1"}};
              }),
              ErrorCode::kModelFormat, "array 'mean' has codec 'meshopt-index-1', which codes");
  expectError(with([](ModelFile& f) { f.header["arrays"][2]["encoding"]["stride"] = 512; }),
              ErrorCode::kModelFormat, "field 'stride' must be an integer in [0, 256]");
  // The faces' corner rotations: present with index-coded faces, each 0, 1 or 2.
  expectError(with([](ModelFile& f) { f.data[f.offsetOf("faces_rotation")] = 3; }),
              ErrorCode::kModelFormat, "array 'faces_rotation' holds 3 at element 0");
  // Without index-coded faces there is nothing to rotate back: the array is then unknown.
  expectError(with([](ModelFile& f) {
                f.header["arrays"][0]["encoding"] = {{"codec", "meshopt-vertex-0"}, {"stride", 12}};
              }),
              ErrorCode::kModelFormat, "unknown array 'faces_rotation'");
  expectError(with([](ModelFile& f) { f.header["arrays"][2]["encoding"]["stride"] = 512; }),
              ErrorCode::kModelFormat, "field 'stride' must be an integer in [0, 256]");
  expectError(with([&](ModelFile& f) { basis(f)["chunks"][0]["components"] = 0; }),
              ErrorCode::kModelFormat, "'components' 0, allowed [1, 42]");
  expectError(with([&](ModelFile& f) { basis(f)["chunks"].erase(0); }), ErrorCode::kModelFormat,
              "the chunks of array 'basis' hold");
  expectError(with([&](ModelFile& f) { basis(f).erase("chunks"); }), ErrorCode::kModelFormat,
              "array 'basis': ");
  expectError(with([](ModelFile& f) { f.header["packing"]["mean_step_mm"] = 0.5; }),
              ErrorCode::kModelFormat, "packing field 'mean_step_mm' is 0.5");
  expectError(with([](ModelFile& f) { f.header["packing"]["vertex_order"] = "index"; }),
              ErrorCode::kModelFormat, "packing field 'vertex_order' is 'index'");
  expectError(with([](ModelFile& f) { f.header.erase("packing"); }), ErrorCode::kModelFormat,
              "lacks the field 'packing'");
  expectError(with([](ModelFile& f) { f.header["packing"]["basis_prediction"] = "none"; }),
              ErrorCode::kModelFormat, "packing field 'basis_prediction' is 'none'");
  // A claim to decode to far more than its encoding can hold is refused before allocating.
  expectError(with([](ModelFile& f) {
                f.header["template"]["triangles"] = 20000;
                f.header["arrays"][0]["shape"] = {20000, 3};
              }),
              ErrorCode::kModelFormat, "cannot decode from");
  // Encoded bytes that are not the codec's (with their checksums made to match).
  for (const char* name : {"faces", "mean"}) {
    ModelFile f = good;
    const std::size_t at = f.offsetOf(name);
    f.data[at] ^= 0xff;  // the codec's header byte
    expectError(f.join(), ErrorCode::kModelFormat,
                "array '" + std::string(name) + "': its encoded bytes do not decode");
  }
  ModelFile f = good;
  f.data[f.offsetOf("basis")] ^= 0xff;
  expectError(f.join(), ErrorCode::kModelFormat, "chunk 0 of array 'basis': its encoded bytes");
  // Without the checksums fixed, a flipped byte in a chunk is that chunk's checksum error.
  std::vector<uint8_t> bad = bytes;
  bad[bytes.size() - 4 - good.data.size() + good.offsetOf("basis") + 3] ^= 0x01;
  expectError(bad, ErrorCode::kModelFormat, "checksum");
}

TEST(ModelFile, FromPartsRejectsInconsistentParts) {
  const TrainedModel trained = prismModel();
  // Rebuild Parts from a model's accessors, then break one thing at a time.
  auto parts = [&] { return testing::partsOf(trained.model); };
  auto rebuilt = ShapeModel::fromParts(parts());
  ASSERT_TRUE(rebuilt.isOk()) << rebuilt.status().toString();
  EXPECT_EQ(rebuilt.value().toBytes(), trained.model.toBytes()) << "re-quantising is idempotent";
  auto expectInvalid = [&](auto change, const std::string& part) {
    ShapeModel::Parts p = parts();
    change(p);
    const Status s = ShapeModel::fromParts(std::move(p)).status();
    EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument) << s.toString();
    EXPECT_TRUE(contains(s.message(), part)) << s.toString();
  };
  expectInvalid([](ShapeModel::Parts& p) { p.faces[5] = 99; }, "face index 99");
  expectInvalid([](ShapeModel::Parts& p) { p.mean[3] = NAN; }, "mean holds a non-finite");
  expectInvalid([](ShapeModel::Parts& p) { p.variances[0] = -1; }, "variances");
  expectInvalid([](ShapeModel::Parts& p) { p.regression.resize(1, 1); }, "regression is 1×1");
  expectInvalid([](ShapeModel::Parts& p) { p.provenanceJson = "[1]"; }, "provenance");
  expectInvalid([](ShapeModel::Parts& p) { p.trainingBodies = 2; }, "fewer than K + 2");
}

TEST(ModelTrain, BadInputsAreNamedErrors) {
  const Mesh tmpl = testing::cylinder(100, 300, 6);
  const MeasurementSet set = prismDefinitions(tmpl);
  std::vector<Mesh> bodies = prismBodies(12, 5);
  TrainOptions options;
  options.maxComponents = 4;
  auto expectInvalid = [&](const std::vector<Mesh>& b, const TrainOptions& o,
                           const std::string& part) {
    const Status s = trainShapeModel(b, tmpl, set, o).status();
    EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument) << s.toString();
    EXPECT_TRUE(contains(s.message(), part)) << s.toString();
  };
  ASSERT_TRUE(trainShapeModel(bodies, tmpl, set, options).isOk());
  std::vector<Mesh> other = bodies;
  other[4] = testing::cylinder(100, 300, 7);
  expectInvalid(other, options, "body 4 does not have the template's topology");
  other = bodies;
  std::swap(other[6].indices[0], other[6].indices[1]);
  expectInvalid(other, options, "body 6 does not have the template's topology");
  other = bodies;
  other[2].positions[5] = NAN;
  expectInvalid(other, options, "body 2 has a non-finite coordinate at vertex 1");
  TrainOptions named = options;
  for (int i = 0; i < 12; ++i) named.bodyIds.push_back("scan_" + std::to_string(i) + ".obj");
  other = bodies;
  other[3].positions.pop_back();
  expectInvalid(other, named, "body 3 (scan_3.obj)");
  TrainOptions fixed = options;
  fixed.components = 10;  // 11 training bodies of 12
  expectInvalid(bodies, fixed, "need N ≥ K + 2");
  TrainOptions bad = options;
  bad.testFraction = 1;
  expectInvalid(bodies, bad, "test fraction");
  bad = options;
  bad.ridgeGrid = {-1};
  expectInvalid(bodies, bad, "ridge grid");
  bad = options;
  bad.provenanceJson = "not json";
  expectInvalid(bodies, bad, "provenance");
  expectInvalid(std::vector<Mesh>(bodies.begin(), bodies.begin() + 2), options, "too few");
}

TEST(ModelTrain, PrismModelInvariants) {
  const TrainedModel t = prismModel();
  const ShapeModel& m = t.model;
  // Columns orthonormal (to the int16 step), weights of the training split centred, the
  // conditional Gaussian with every measurement equal to the stored regression.
  const Eigen::MatrixXd gram = m.basis().transpose() * m.basis();
  EXPECT_LT((gram - Eigen::MatrixXd::Identity(gram.rows(), gram.cols())).cwiseAbs().maxCoeff(),
            1e-3);
  EXPECT_LT(m.jointMean().head(m.components()).cwiseAbs().maxCoeff(), 1e-3);
  for (int j = 0; j < 3; ++j) {
    Eigen::VectorXd p = m.jointMean().tail(4) + Eigen::VectorXd::Constant(4, 5.0 * j);
    std::vector<int> all = {0, 1, 2, 3};
    EXPECT_LT((conditionOnMeasurements(m, all, p).weights - m.regress(p)).norm(), 1e-6);
  }
  // The report is complete and consistent with the model.
  EXPECT_EQ(t.report.components, static_cast<int>(m.components()));
  EXPECT_EQ(t.report.heldOutReconstruction.size(),
            static_cast<std::size_t>(t.report.maxComponents));
  EXPECT_EQ(t.report.ridgeCv.size(), TrainOptions().ridgeGrid.size());
  EXPECT_FALSE(t.report.toJson().empty());
}

// A model trained on measurements no code knows by name ("girth", "height", "width", "mass" of
// the prisms) estimates them: a measurement's plausible range comes from the model, the range its
// definition states or else the population's mean ± kPlausibleRangeSd SD.
TEST(ModelTrain, NewMeasurementsTakeTheirPlausibleRangeFromTheModel) {
  const Mesh tmpl = testing::cylinder(100, 300, 6);
  MeasurementSet set = prismDefinitions(tmpl);
  set.measurements[1].plausibleRange = PlausibleRange{200, 400};  // "height" states its own
  TrainOptions options;
  options.maxComponents = 6;
  options.testFraction = 0.2;
  options.seed = 7;
  auto trained = trainShapeModel(prismBodies(20, 3), tmpl, set, options);
  ASSERT_TRUE(trained.isOk()) << trained.status().toString();
  const ShapeModel& m = trained.value().model;
  const auto k = static_cast<Eigen::Index>(m.components());
  const int girth = m.measurementIndex("girth");
  ASSERT_GE(girth, 0);
  const double mean = m.jointMean()[k + girth];
  const double sd = std::sqrt(m.jointCovariance()(k + girth, k + girth));
  const PlausibleRange range = m.plausibleRange(static_cast<std::size_t>(girth));
  EXPECT_DOUBLE_EQ(range.min, mean - kPlausibleRangeSd * sd);
  EXPECT_DOUBLE_EQ(range.max, mean + kPlausibleRangeSd * sd);
  EXPECT_EQ(m.plausibleRange(1).min, 200);
  EXPECT_EQ(m.plausibleRange(1).max, 400);
  // The stated range travels in the model file.
  const std::vector<uint8_t> bytes = m.toBytes();
  auto loaded = ShapeModel::fromBytes(bytes.data(), bytes.size());
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  EXPECT_EQ(loaded.value().plausibleRange(1).max, 400);
  EXPECT_EQ(loaded.value().plausibleRange(static_cast<std::size_t>(girth)).max, range.max);

  auto estimator = Estimator::create(m);
  ASSERT_TRUE(estimator.isOk()) << estimator.status().toString();
  EstimateOptions linear;
  linear.stages = EstimateStages::kLinear;
  auto e = estimator.value().estimate({{"girth", mean + sd}, {"height", 310}}, linear);
  ASSERT_TRUE(e.isOk()) << e.status().toString();
  EXPECT_TRUE(std::isfinite(e.value().achieved.at("girth")));
  for (const MeasurementValues& outside :
       {MeasurementValues{{"girth", range.max + 1}}, MeasurementValues{{"height", 401}}}) {
    auto refused = estimator.value().estimate(outside, linear);
    ASSERT_FALSE(refused.isOk());
    EXPECT_EQ(refused.status().code(), ErrorCode::kMeasurementOutOfRange);
  }
}

// The expected conditional error against sampling: draw (W, P) from the model's joint Gaussian,
// predict W from the given P, and average the squared vertex distances of the predicted bodies.
TEST(ModelTrain, ExpectedConditionalErrorMatchesSampling) {
  const ShapeModel& m = prismModel().model;
  const Eigen::Index k = static_cast<Eigen::Index>(m.components());
  const Eigen::MatrixXd chol = m.jointCovariance().llt().matrixL();
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  constexpr int kSamples = 4000;
  for (const std::vector<int>& given : std::vector<std::vector<int>>{{0}, {0, 2}, {0, 1, 2, 3}}) {
    Eigen::VectorXd squared = Eigen::VectorXd::Zero(m.basis().rows() / 3);
    for (int s = 0; s < kSamples; ++s) {
      Eigen::VectorXd z(chol.rows());
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = normal(rng);
      const Eigen::VectorXd x = m.jointMean() + chol * z;
      Eigen::VectorXd values(static_cast<Eigen::Index>(given.size()));
      for (std::size_t a = 0; a < given.size(); ++a) values[a] = x[k + given[a]];
      const Eigen::VectorXd e =
          m.basis() * (conditionOnMeasurements(m, given, values).weights - x.head(k));
      for (Eigen::Index v = 0; v < squared.size(); ++v)
        squared[v] += e.segment<3>(3 * v).squaredNorm();
    }
    const double sampled = (squared / kSamples).cwiseSqrt().mean();
    const double expected = expectedConditionalVertexRms(m, given);
    EXPECT_NEAR(expected, sampled, 0.03 * sampled) << given.size() << " given";
    EXPECT_GT(expected, 0);
  }
  // More measurements, less error.
  EXPECT_LT(expectedConditionalVertexRms(m, {0, 1, 2, 3}), expectedConditionalVertexRms(m, {0}));
}

TEST(ModelTrain, ComponentRules) {
  const Mesh tmpl = testing::cylinder(100, 300, 6);
  const MeasurementSet set = prismDefinitions(tmpl);
  const std::vector<Mesh> bodies = prismBodies(20, 9);
  auto train = [&](auto change) {
    TrainOptions o;
    o.maxComponents = 8;
    change(o);
    auto t = trainShapeModel(bodies, tmpl, set, o);
    EXPECT_TRUE(t.isOk()) << t.status().toString();
    return std::move(t).value();
  };
  TrainedModel t = train([](TrainOptions& o) { o.components = 5; });
  EXPECT_EQ(t.model.components(), 5u);
  EXPECT_EQ(t.report.heldOutReconstruction.size(), 5u);
  t = train([](TrainOptions& o) { o.testFraction = 0; });
  EXPECT_EQ(t.model.components(), 8u);
  EXPECT_TRUE(t.report.heldOutReconstruction.empty());
  EXPECT_TRUE(t.model.testIds().empty());
  EXPECT_EQ(t.model.trainingBodies(), 20u);
  t = train([](TrainOptions& o) { o.kTargetMeanMm = 1e6; });
  EXPECT_EQ(t.model.components(), 1u);
  t = train([](TrainOptions& o) { o.maxComponents = 100; });  // clamped to n − 2 = 16
  EXPECT_EQ(t.report.maxComponents, 16);
  // The default rule: the smallest K within 0.1 mm of the error at Kmax.
  t = train([](TrainOptions&) {});
  const auto& rows = t.report.heldOutReconstruction;
  const double limit = rows.back().meanMm + 0.1;
  EXPECT_LE(rows[t.model.components() - 1].meanMm, limit);
  if (t.model.components() > 1) EXPECT_GT(rows[t.model.components() - 2].meanMm, limit);
  // A density for body_mass replaces the definitions' one.
  t = train([](TrainOptions& o) { o.densityKgPerM3 = 1010; });
  EXPECT_DOUBLE_EQ(t.model.densityKgPerM3(), 1010);
  EXPECT_DOUBLE_EQ(t.model.definitions().measurements[3].densityKgPerM3, 1010);
}

// --- the body model: 60 bodies from the MakeHuman basis with random sliders. Half the slider
// ranges (spread 0.5): at full spread every one of the 96 sliders is anywhere in its range and
// 54 bodies of statures from 1.3 to 2.3 m are too few for any linear model to generalise.

struct BodyModel {
  std::vector<Mesh> bodies;
  TrainedModel trained;
  double seconds = 0;
};

const BodyModel& bodyModel() {
  static const BodyModel* made = [] {
    const BodyBasis& basis = testing::bodyBasis();
    auto* out = new BodyModel{{}, prismModel(), 0};
    for (unsigned i = 0; i < 60; ++i) {
      auto body = basis.build(testing::randomSliders(basis, 1000 + i, 0.5));
      EXPECT_TRUE(body.isOk()) << body.status().toString();
      out->bodies.push_back(std::move(body).value());
    }
    auto text = io::readTextFile(BODYFIT_DATA_DIR "/measurements.json");
    EXPECT_TRUE(text.isOk());
    auto set = MeasurementSet::fromJson(text.value());
    EXPECT_TRUE(set.isOk()) << set.status().toString();
    TrainOptions options;
    // int16, as build-models writes (60 bodies leave the packed step's error above 0.1 mm: the
    // trainer would fall back to float32).
    options.basisStorage = BasisStorage::kInt16;
    options.evaluationSubsets = {{"stature", "body_mass", "chest_circumference",
                                  "waist_circumference", "hip_circumference"}};
    options.provenanceJson = R"({"source": "model_test: 60 random-slider MakeHuman bodies"})";
    const auto start = std::chrono::steady_clock::now();
    auto trained = trainShapeModel(out->bodies, basis.templateMesh(), set.value(), options);
    out->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_TRUE(trained.isOk()) << trained.status().toString();
    if (!trained.isOk()) std::abort();
    out->trained = std::move(trained).value();
    return out;
  }();
  return *made;
}

double meanVertexDistance(const Mesh& a, const Mesh& b) {
  double sum = 0;
  for (std::size_t v = 0; v < a.vertexCount(); ++v) sum += (a.vertex(v) - b.vertex(v)).norm();
  return sum / static_cast<double>(a.vertexCount());
}

TEST(ModelBodies, TrainsReconstructsAndRoundTrips) {
  const BodyModel& b = bodyModel();
  const ShapeModel& m = b.trained.model;
  const TrainingReport& r = b.trained.report;
  std::printf(
      "trained N = %d (+%d held out), K = %d of %d in %.2f s (measure %.2f, PCA %.2f, "
      "select %.2f, regression %.2f)\n%s\n",
      r.trainingBodies, r.testBodies, r.components, r.maxComponents, b.seconds, r.secondsMeasure,
      r.secondsPca, r.secondsSelect, r.secondsRegression, r.toJson().c_str());
  EXPECT_EQ(m.vertexCount(), 13380u);
  EXPECT_EQ(m.trainingBodies(), 54u);
  EXPECT_EQ(m.testIndices().size(), 6u);
  EXPECT_EQ(m.measurementCount(), 24u);

  const std::vector<uint8_t> bytes = m.toBytes();
  auto loaded = ShapeModel::fromBytes(bytes.data(), bytes.size());
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  EXPECT_EQ(loaded.value().toBytes(), bytes);
  std::printf("model file: %zu bytes (K = %zu, int16 basis)\n", bytes.size(), m.components());

  // reconstruct(project(x)) on training bodies: small, and never worse with more components.
  for (std::size_t i = 0; i < 60; i += 11) {
    bool held = false;
    for (uint32_t t : m.testIndices()) held |= t == i;
    if (held) continue;
    const double e = meanVertexDistance(m.reconstruct(m.project(b.bodies[i])), b.bodies[i]);
    EXPECT_LT(e, 3.0) << "body " << i;
  }
  for (std::size_t k = 1; k < r.trainingReconstruction.size(); ++k) {
    EXPECT_LE(r.trainingReconstruction[k].meanMm, r.trainingReconstruction[k - 1].meanMm + 1e-9);
    EXPECT_LE(r.heldOutReconstruction[k].meanMm, r.heldOutReconstruction[k - 1].meanMm + 0.05);
  }
  EXPECT_LT(r.heldOutReconstruction.back().meanMm, r.heldOutReconstruction.front().meanMm / 2);
  // Explained variance descending and below 1 in total.
  for (Eigen::Index k = 1; k < m.explainedVariance().size(); ++k)
    EXPECT_LE(m.explainedVariance()[k], m.explainedVariance()[k - 1]);
  EXPECT_LE(m.explainedVariance().sum(), 1.0);
  // The int16 basis costs far less than 0.1 mm anywhere on any body.
  EXPECT_EQ(m.basisStorage(), BasisStorage::kInt16);
  EXPECT_TRUE(r.quantised);
  EXPECT_LE(r.quantisationMaxErrorMm, 0.1);
  std::printf("quantisation: max vertex effect %.5f mm\n", r.quantisationMaxErrorMm);
  // The held-out regression is reported, and better than the mean body.
  double meanBody = 0;
  for (uint32_t t : m.testIndices()) meanBody += meanVertexDistance(m.meanMesh(), b.bodies[t]);
  meanBody /= static_cast<double>(m.testIndices().size());
  std::printf("held out: mean body %.2f mm, regression on all 24 %.2f mm, on 5 %.2f mm\n", meanBody,
              r.heldOutRegression.meanMm, r.heldOutSubsets.at(0).meanMm);
  EXPECT_LT(r.heldOutRegression.meanMm, meanBody);
  EXPECT_GT(r.heldOutRegression.meanMm, 0);
}

TEST(ModelBodies, RegressedHeldOutBodiesMeasureClose) {
  const BodyModel& b = bodyModel();
  const ShapeModel& m = b.trained.model;
  auto measurer = Measurer::create(m.meanMesh(), m.definitions());
  ASSERT_TRUE(measurer.isOk()) << measurer.status().toString();
  const std::vector<std::string> names = m.measurementNames();
  std::vector<double> sumAbs(names.size(), 0), maxAbs(names.size(), 0);
  for (uint32_t t : m.testIndices()) {
    auto truth = measurer.value().measure(b.bodies[t]);
    ASSERT_TRUE(truth.isOk());
    const Eigen::VectorXd p = Eigen::Map<const Eigen::VectorXd>(
        truth.value().data(), static_cast<Eigen::Index>(truth.value().size()));
    const Mesh predicted = m.reconstruct(m.regress(p));
    auto got = measurer.value().measure(predicted);
    ASSERT_TRUE(got.isOk()) << got.status().toString();
    for (std::size_t j = 0; j < names.size(); ++j) {
      const double e = std::abs(got.value()[j] - truth.value()[j]);
      sumAbs[j] += e / static_cast<double>(m.testIndices().size());
      maxAbs[j] = std::max(maxAbs[j], e);
    }
  }
  std::printf("held-out |measured(regressed body) - given| (mm; kg for body_mass):\n");
  for (std::size_t j = 0; j < names.size(); ++j) {
    std::printf("  %-26s mean %7.2f  max %7.2f\n", names[j].c_str(), sumAbs[j], maxAbs[j]);
    // The linear stage is approximate (stages 1-2 refine it). Measured on these random-slider
    // bodies, since the basis has the head's sliders too: max 26.0 mm (neck), 3.04 kg.
    EXPECT_LT(maxAbs[j], names[j] == "body_mass" ? 4.0 : 32.0) << names[j];
  }
  EXPECT_LT(sumAbs[m.measurementIndex("stature")], 8.0);  // measured 3.2 mm
}

// --- the CLI

using bodyfit::testing::CliRun;
using bodyfit::testing::runCli;

fs::path freshDir(const std::string& name) {
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("bodyfit_model_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(ModelCli, TrainAndModelInfo) {
  const BodyBasis& basis = testing::bodyBasis();
  const fs::path dir = freshDir("train");
  const fs::path meshes = dir / "meshes";
  fs::create_directories(meshes);
  for (unsigned i = 0; i < 40; ++i) {
    auto body = basis.build(testing::randomSliders(basis, 2000 + i, 0.8));
    ASSERT_TRUE(body.isOk());
    char name[32];
    std::snprintf(name, sizeof name, "body_%02u.obj", i);
    ASSERT_TRUE(io::writeObj((meshes / name).string(), body.value()).isOk());
  }
  const std::string model = (dir / "model.bin").string();
  CliRun run = runCli("train --meshes " + meshes.string() + " --out " + model +
                      " --max-components 12 --seed 3 --report " + (dir / "report.json").string());
  ASSERT_EQ(run.exitCode, 0) << run.output;
  EXPECT_TRUE(contains(run.output, "\"held_out_reconstruction\"")) << run.output;
  EXPECT_TRUE(contains(run.output, "\"ridge_cv\"")) << run.output;
  EXPECT_TRUE(fs::exists(dir / "report.json"));

  run = runCli("model-info --model " + model, false);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  const ordered_json info = ordered_json::parse(run.output, nullptr, false);
  ASSERT_FALSE(info.is_discarded()) << run.output;
  for (const char* key : {"vertices", "faces", "components", "training_bodies",
                          "explained_variance", "measurements", "population", "provenance"})
    EXPECT_TRUE(info.contains(key)) << key;
  EXPECT_EQ(info["vertices"], 13380);
  EXPECT_EQ(info["faces"], 26756);
  EXPECT_EQ(info["training_bodies"], 36);
  EXPECT_LE(info["components"].get<int>(), 12);
  EXPECT_EQ(info["explained_variance"].size(), info["components"].get<std::size_t>());
  EXPECT_EQ(info["measurements"]["names"].size(), 24u);
  EXPECT_EQ(info["measurements"]["units"]["body_mass"], "kg");
  EXPECT_EQ(info["measurements"]["units"]["stature"], "mm");
  EXPECT_TRUE(info["measurements"]["definitions"]["landmarks"].is_array());
  EXPECT_EQ(info["population"]["names"].size(), 24u);
  EXPECT_EQ(info["population"]["mean"].size(), 24u);
  ASSERT_EQ(info["population"]["covariance"].size(), 24u);
  EXPECT_EQ(info["population"]["covariance"][0].size(), 24u);
  const double stature = info["population"]["mean"][0].get<double>();
  EXPECT_GT(stature, 1300);
  EXPECT_LT(stature, 2100);
  EXPECT_EQ(info["provenance"]["tool"], "bodyfit train");
  EXPECT_EQ(info["provenance"]["meshes"]["files"], 40);
  EXPECT_EQ(info["provenance"]["training"]["seed"], 3);
  EXPECT_EQ(info["test_split"]["count"], 4);

  // The same folder again: the same bytes.
  const std::string again = (dir / "again.bin").string();
  ASSERT_EQ(runCli("train --meshes " + meshes.string() + " --out " + again +
                   " --max-components 12 --seed 3")
                .exitCode,
            0);
  EXPECT_EQ(io::readFile(model).value(), io::readFile(again).value());

  // One body of another topology: an error naming that file.
  fs::copy_file(BODYFIT_FIXTURES_DIR "/cube_quads.obj", meshes / "body_17b.obj");
  run = runCli("train --meshes " + meshes.string() + " --out " + (dir / "bad.bin").string());
  EXPECT_EQ(run.exitCode, 1) << run.output;
  EXPECT_TRUE(contains(run.output, "body_17b.obj")) << run.output;
  EXPECT_TRUE(contains(run.output, "topology")) << run.output;
  EXPECT_FALSE(fs::exists(dir / "bad.bin"));

  // A corrupt model file: a typed error naming the file.
  std::vector<uint8_t> bytes = io::readFile(model).value();
  bytes.resize(bytes.size() / 2);
  ASSERT_TRUE(io::writeFile((dir / "half.bin").string(), bytes).isOk());
  run = runCli("model-info --model " + (dir / "half.bin").string());
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_TRUE(contains(run.output, "ModelFormat")) << run.output;
  EXPECT_TRUE(contains(run.output, "half.bin")) << run.output;
  EXPECT_TRUE(contains(run.output, "truncated")) << run.output;
  EXPECT_EQ(runCli("train --out x.bin").exitCode, 1);
  EXPECT_EQ(runCli("model-info").exitCode, 1);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace bodyfit
