// The packed model file (BasisStorage::kPacked): the error budget of its quantisation on the
// default models, its round trip, and the typed errors of its encoded arrays and chunks.
//
// The budget (issue 18): against the model it was packed from, on 1,000 random weight vectors
// with every weight uniform within ±3 SD, no vertex moves by more than 0.1 mm. The reference is
// the committed model with every basis value and mean coordinate moved off the packed grid by a
// random fraction of a step, up to half a step either way (an unquantised model, as a trainer or an
// older file has it) — or, when BODYFIT_REFERENCE_MODELS names a folder, that folder's
// female/male.bfmodel (e.g. the int16 models of format version 1 the committed ones were converted
// from).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <random>

#include "bodyfit/mesh_codec.h"
#include "bodyfit/model.h"
#include "core/model_parts.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

using nlohmann::ordered_json;

const std::string kModels = std::string(BODYFIT_DATA_DIR) + "/models";

ShapeModel readModel(const std::string& path) {
  auto bytes = io::readFile(path);
  EXPECT_TRUE(bytes.isOk()) << path;
  if (!bytes.isOk()) std::abort();
  auto model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
  EXPECT_TRUE(model.isOk()) << path << ": " << model.status().toString();
  if (!model.isOk()) std::abort();
  return std::move(model).value();
}

// The largest vertex distance between the two models' bodies over `count` weight vectors drawn
// uniformly within ±3 SD of each component.
double maxDeviationMm(const ShapeModel& a, const ShapeModel& b, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-3, 3);
  const Eigen::Index k = static_cast<Eigen::Index>(a.components());
  double worst = 0;
  for (int i = 0; i < count; ++i) {
    Eigen::VectorXd w(k);
    for (Eigen::Index c = 0; c < k; ++c) w[c] = u(rng) * std::sqrt(a.variances()[c]);
    const Eigen::VectorXd d = (a.basis() - b.basis()) * w + (a.mean() - b.mean());
    for (Eigen::Index v = 0; v < d.size() / 3; ++v)
      worst = std::max(worst, d.segment<3>(3 * v).norm());
  }
  return worst;
}

class PackedDefaultModel : public ::testing::TestWithParam<std::string> {};

TEST_P(PackedDefaultModel, ReconstructionWithinATenthOfAMillimetre) {
  const ShapeModel committed = readModel(kModels + "/" + GetParam() + ".bfmodel");
  ASSERT_EQ(committed.basisStorage(), BasisStorage::kPacked) << "pack the committed models";
  std::optional<ShapeModel> reference;
  if (const char* dir = std::getenv("BODYFIT_REFERENCE_MODELS")) {
    reference = readModel(std::string(dir) + "/" + GetParam() + ".bfmodel");
  } else {
    // Off the grid by up to a whole step of each value's quantiser.
    ShapeModel::Parts p = testing::partsOf(committed);
    p.basisStorage = BasisStorage::kFloat32;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    for (Eigen::Index c = 0; c < p.basis.cols(); ++c) {
      const double step = committed.packedStepMm() / std::sqrt(p.variances[c]);
      for (Eigen::Index r = 0; r < p.basis.rows(); ++r) p.basis(r, c) += u(rng) * step;
    }
    for (Eigen::Index i = 0; i < p.mean.size(); ++i) p.mean[i] += u(rng) * kPackedMeanStepMm;
    auto unquantised = ShapeModel::fromParts(std::move(p));
    ASSERT_TRUE(unquantised.isOk()) << unquantised.status().toString();
    reference = std::move(unquantised).value();
  }
  auto packed = reference->withBasisStorage(BasisStorage::kPacked, committed.packedStepMm());
  ASSERT_TRUE(packed.isOk()) << packed.status().toString();
  // Not the same model: the test measures a real quantisation.
  ASSERT_NE(packed.value().basis(), reference->basis());
  const double worst = maxDeviationMm(*reference, packed.value(), 1000, 5);
  std::printf(
      "%s: packed (step %.5f mm/SD) vs reference, max vertex deviation %.4f mm over 1,000 "
      "weight vectors within ±3 SD\n",
      GetParam().c_str(), committed.packedStepMm(), worst);
  EXPECT_LE(worst, 0.1);
  EXPECT_GT(worst, 0.0);
  // The file round trip changes nothing further.
  const std::vector<uint8_t> bytes = packed.value().toBytes();
  auto loaded = ShapeModel::fromBytes(bytes.data(), bytes.size());
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  EXPECT_EQ(loaded.value().basis(), packed.value().basis());
  EXPECT_EQ(loaded.value().mean(), packed.value().mean());
  EXPECT_EQ(loaded.value().toBytes(), bytes);
}

// The index codec may rotate a triangle's corners; the file undoes it, so every triangle comes
// back with its corners in their order (measurement paths name points by triangle and
// barycentric coordinates). Checked with every triangle's corners rotated by its index mod 3.
TEST_P(PackedDefaultModel, TrianglesKeepTheirCornerOrder) {
  const ShapeModel committed = readModel(kModels + "/" + GetParam() + ".bfmodel");
  ShapeModel::Parts p = testing::partsOf(committed);
  for (std::size_t t = 0; 3 * t < p.faces.size(); ++t)
    std::rotate(p.faces.begin() + static_cast<std::ptrdiff_t>(3 * t),
                p.faces.begin() + static_cast<std::ptrdiff_t>(3 * t + t % 3),
                p.faces.begin() + static_cast<std::ptrdiff_t>(3 * t + 3));
  p.basisStorage = BasisStorage::kPacked;
  auto rotated = ShapeModel::fromParts(p);
  ASSERT_TRUE(rotated.isOk()) << rotated.status().toString();
  const std::vector<uint8_t> bytes = rotated.value().toBytes();
  auto back = ShapeModel::fromBytes(bytes.data(), bytes.size());
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  EXPECT_EQ(back.value().faces(), p.faces);
  EXPECT_EQ(committed.faces(), readModel(kModels + "/" + GetParam() + ".bfmodel").faces());
}

TEST_P(PackedDefaultModel, IsSmallAndLeadingComponentsComeFirst) {
  auto bytes = io::readFile(kModels + "/" + GetParam() + ".bfmodel");
  ASSERT_TRUE(bytes.isOk());
  uint32_t headerBytes = 0;
  std::memcpy(&headerBytes, bytes.value().data() + 12, 4);
  const auto header =
      ordered_json::parse(bytes.value().begin() + 16, bytes.value().begin() + 16 + headerBytes);
  std::vector<std::string> order;
  for (const auto& a : header["arrays"]) order.push_back(a["name"]);
  EXPECT_EQ(order, (std::vector<std::string>{
                       "faces", "faces_rotation", "mean", "variances", "joint_mean",
                       "joint_covariance", "regression", "rig_tap_vertices", "rig_tap_weights",
                       "rig_skin_joints", "rig_skin_weights", "basis_scale", "basis"}));
  const auto& chunks = header["arrays"].back()["chunks"];
  ASSERT_GE(chunks.size(), 2u);
  EXPECT_EQ(chunks[0]["components"], 2);
  // Raw (before gzip; the sizes over the wire are bench/first_body.mjs's): the int16 file of
  // format version 1 with the rig was 3.73 MB.
  EXPECT_LT(bytes.value().size(), 1'350'000u);
}

// Every prefix ending at a chunk boundary: its model's linear bodies are the whole model's
// without the missing components; shorter prefixes are "incomplete"; a flipped byte in a chunk
// is that chunk's checksum error.
TEST_P(PackedDefaultModel, PrefixesGiveTheLeadingComponents) {
  auto read = io::readFile(kModels + "/" + GetParam() + ".bfmodel");
  ASSERT_TRUE(read.isOk());
  const std::vector<uint8_t>& bytes = read.value();
  auto whole = ShapeModel::fromBytes(bytes.data(), bytes.size());
  ASSERT_TRUE(whole.isOk());
  const ShapeModel& full = whole.value();
  uint32_t headerBytes = 0;
  std::memcpy(&headerBytes, bytes.data() + 12, 4);
  const auto header = ordered_json::parse(bytes.begin() + 16, bytes.begin() + 16 + headerBytes);
  const std::size_t dataStart = ((16 + headerBytes + 3) & ~3u) + 4;
  const auto& basis = header["arrays"].back();
  std::size_t end = dataStart + basis["offset"].get<std::size_t>();
  const std::vector<int> given = {0, 1, 2};
  Eigen::VectorXd values(3);
  for (int i = 0; i < 3; ++i) values[i] = full.jointMean()[full.components() + i] * 1.03;
  const Eigen::VectorXd fullWeights = conditionOnMeasurements(full, given, values).weights;
  auto early = ShapeModel::fromPrefix(bytes.data(), end + 10);
  ASSERT_FALSE(early.isOk());
  EXPECT_NE(early.status().message().find("incomplete"), std::string::npos)
      << early.status().toString();
  std::size_t components = 0;
  for (const auto& chunk : basis["chunks"]) {
    end += chunk["bytes"].get<std::size_t>();
    components += chunk["components"].get<std::size_t>();
    auto prefix = ShapeModel::fromPrefix(bytes.data(), end);
    ASSERT_TRUE(prefix.isOk()) << prefix.status().toString();
    const ShapeModel& m = prefix.value().model;
    EXPECT_EQ(prefix.value().fileBytes, bytes.size());
    ASSERT_EQ(m.components(), components);
    EXPECT_EQ(m.basis(), full.basis().leftCols(static_cast<Eigen::Index>(components)));
    EXPECT_EQ(m.mean(), full.mean());
    const Eigen::VectorXd w = conditionOnMeasurements(m, given, values).weights;
    EXPECT_LT((w - fullWeights.head(w.size())).cwiseAbs().maxCoeff(), 1e-6 * fullWeights.norm());
  }
  EXPECT_EQ(components, full.components());
  std::vector<uint8_t> bad = bytes;
  bad[dataStart + basis["offset"].get<std::size_t>() + 100] ^= 0x40;
  auto corrupt = ShapeModel::fromPrefix(bad.data(), end - 1);
  ASSERT_FALSE(corrupt.isOk());
  EXPECT_NE(corrupt.status().message().find("chunk 0 of array 'basis' fails its checksum"),
            std::string::npos)
      << corrupt.status().toString();
  auto corruptWhole = ShapeModel::fromBytes(bad.data(), bad.size());
  EXPECT_EQ(corruptWhole.status().code(), ErrorCode::kModelFormat);
}

INSTANTIATE_TEST_SUITE_P(Sexes, PackedDefaultModel, ::testing::Values("female", "male"));

}  // namespace
}  // namespace bodyfit
