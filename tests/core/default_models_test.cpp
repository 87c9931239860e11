// The committed default models (data/models) and the command that rebuilds them: the models load
// and say what they are, their populations match ANSUR II within the targets, and a
// reduced-N `bodyfit build-models` run gives the same bytes on 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bodyfit/model.h"
#include "core/cli_run.h"
#include "io/file_io.h"
#include "population/population.h"

namespace bodyfit {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const std::string kModels = std::string(BODYFIT_DATA_DIR) + "/models";

using bodyfit::testing::CliRun;
using bodyfit::testing::runCli;

json readJson(const std::string& path) {
  auto text = io::readTextFile(path);
  EXPECT_TRUE(text.isOk()) << path;
  return json::parse(text.isOk() ? text.value() : "null", nullptr, false);
}

class DefaultModel : public ::testing::TestWithParam<std::string> {};

TEST_P(DefaultModel, LoadsAndDescribesItself) {
  const std::string path = kModels + "/" + GetParam() + ".bfmodel";
  auto bytes = io::readFile(path);
  ASSERT_TRUE(bytes.isOk()) << bytes.status().toString();
  auto model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
  ASSERT_TRUE(model.isOk()) << model.status().toString();
  EXPECT_EQ(model.value().vertexCount(), 13380u);
  // The loaded model keeps only the dequantised basis; writing it back re-derives the int16
  // values from it, which must give the shipped file to the byte.
  EXPECT_TRUE(model.value().toBytes() == bytes.value()) << "re-serialised model differs";

  const CliRun run = runCli("model-info --model " + path);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  const json info = json::parse(run.output, nullptr, false);
  ASSERT_FALSE(info.is_discarded()) << run.output.substr(0, 400);
  EXPECT_EQ(info["vertices"], 13380);
  EXPECT_EQ(info["faces"], 26756);
  // N ≥ 1500 per sex (issue 4); 10 % of the population is held out.
  EXPECT_GE(info["training_bodies"].get<int>(), 1500);
  EXPECT_GE(info["components"].get<int>(), 10);
  EXPECT_GT(info["cumulative_explained_variance"].get<double>(), 0.99);
  EXPECT_EQ(info["measurements"]["names"].size(), 24u);
  EXPECT_EQ(info["measurements"]["units"]["body_mass"], "kg");
  EXPECT_EQ(info["population"]["names"].size(), 24u);
  EXPECT_EQ(info["population"]["covariance"].size(), 24u);
  const json& provenance = info["provenance"];
  EXPECT_EQ(provenance["sex"], GetParam());
  EXPECT_EQ(provenance["tool_version"], "0.1.0");
  EXPECT_EQ(provenance["sources"].size(), 2u);
  // Physiological whole-body densities are ~1010–1100 kg/m³; the calibrated one absorbs the
  // MakeHuman shapes' volume bias too, so only a broad band is asserted (the value is reported).
  EXPECT_GT(info["density_kg_m3"].get<double>(), 950);
  EXPECT_LT(info["density_kg_m3"].get<double>(), 1250);
}

// A model measures with the definitions it was built with: they must be the committed
// data/measurements.json (bar body_mass's density, which the build calibrates), or the model's
// population statistics describe other measurements than its users get.
TEST_P(DefaultModel, WasBuiltWithTheCommittedDefinitions) {
  auto bytes = io::readFile(kModels + "/" + GetParam() + ".bfmodel");
  ASSERT_TRUE(bytes.isOk()) << bytes.status().toString();
  auto model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
  ASSERT_TRUE(model.isOk()) << model.status().toString();
  auto text = io::readTextFile(std::string(BODYFIT_DATA_DIR) + "/measurements.json");
  ASSERT_TRUE(text.isOk());
  auto committed = MeasurementSet::fromJson(text.value());
  ASSERT_TRUE(committed.isOk()) << committed.status().toString();
  MeasurementSet inModel = model.value().definitions();
  ASSERT_EQ(inModel.measurements.size(), committed.value().measurements.size());
  for (std::size_t i = 0; i < inModel.measurements.size(); ++i)
    inModel.measurements[i].densityKgPerM3 = committed.value().measurements[i].densityKgPerM3;
  EXPECT_EQ(inModel.toJson(), committed.value().toJson())
      << "data/models was built with other definitions: run bodyfit build-models";
}

// The population behind each model, measured with the measurement engine (the achieved values
// in the committed population file), against ANSUR II: mean within 0.1 SD, SD within 10 %,
// pairwise correlations within 0.1, every measurement (arm_length too, though the population fit
// leaves it out: docs/models.md).
TEST_P(DefaultModel, PopulationMatchesAnsur) {
  const json pop = readJson(kModels + "/" + GetParam() + "-population.json");
  ASSERT_TRUE(pop.is_object());
  auto text = io::readTextFile(std::string(BODYFIT_DATA_DIR) + "/ansur2_stats.json");
  ASSERT_TRUE(text.isOk());
  auto stats = population::parseAnsurStats(text.value(), GetParam());
  ASSERT_TRUE(stats.isOk()) << stats.status().toString();
  const std::vector<std::string> names = pop["measurements"];
  const json& bodies = pop["bodies"];
  ASSERT_GE(bodies.size(), 1500u);
  const auto n = static_cast<Eigen::Index>(bodies.size());
  const auto m = static_cast<Eigen::Index>(names.size());
  Eigen::MatrixXd x(n, m);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < m; ++j) x(i, j) = bodies[i]["achieved"][j].get<double>();
  const Eigen::RowVectorXd mean = x.colwise().mean();
  const Eigen::MatrixXd centred = x.rowwise() - mean;
  const Eigen::MatrixXd cov = centred.transpose() * centred / static_cast<double>(n - 1);
  for (Eigen::Index a = 0; a < m; ++a) {
    const int sa = stats.value().indexOf(names[a]);
    ASSERT_GE(sa, 0) << names[a];
    const double sd = std::sqrt(cov(a, a));
    EXPECT_LT(std::abs(mean[a] - stats.value().mean[sa]) / stats.value().sd[sa], 0.1) << names[a];
    EXPECT_LT(std::abs(sd / stats.value().sd[sa] - 1), 0.1) << names[a];
    for (Eigen::Index b = 0; b < a; ++b) {
      const int sb = stats.value().indexOf(names[b]);
      const double r = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
      EXPECT_LT(std::abs(r - stats.value().correlation(sa, sb)), 0.1)
          << names[a] << " / " << names[b];
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Sexes, DefaultModel, ::testing::Values("female", "male"));

// The builder itself, at a reduced N: it runs, its models load, and the bytes do not depend on
// the thread count (the full build is deterministic the same way; docs/models.md).
TEST(BuildModels, ReducedBuildIsDeterministicAcrossThreads) {
  const fs::path dir = fs::path(::testing::TempDir()) / "build_models";
  fs::remove_all(dir);
  const std::string common = " build-models --n 24 --pilot 30 --seed 7 --ansur-stats " +
                             std::string(BODYFIT_DATA_DIR) + "/ansur2_stats.json --report ";
  const CliRun one = runCli(common + (dir / "one.md").string() + " --threads 1 --out-dir " +
                            (dir / "one").string());
  ASSERT_EQ(one.exitCode, 0) << one.output;
  const CliRun two = runCli(common + (dir / "two.md").string() + " --threads 2 --out-dir " +
                            (dir / "two").string());
  ASSERT_EQ(two.exitCode, 0) << two.output;
  for (const char* file :
       {"female.bfmodel", "male.bfmodel", "female-population.json", "male-population.json"}) {
    auto a = io::readFile((dir / "one" / file).string());
    auto b = io::readFile((dir / "two" / file).string());
    ASSERT_TRUE(a.isOk() && b.isOk()) << file;
    EXPECT_TRUE(a.value() == b.value()) << file << " differs between 1 and 2 threads";
  }
  auto bytes = io::readFile((dir / "one" / "male.bfmodel").string());
  ASSERT_TRUE(bytes.isOk());
  EXPECT_TRUE(ShapeModel::fromBytes(bytes.value().data(), bytes.value().size()).isOk());
  auto report = io::readTextFile((dir / "one.md").string());
  ASSERT_TRUE(report.isOk());
  EXPECT_NE(report.value().find("Population vs ANSUR II"), std::string::npos);
}

TEST(BuildModels, BadOptionsNameTheOption) {
  const CliRun run = runCli("build-models --n zero --out-dir " + ::testing::TempDir());
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("--n must be an integer"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace bodyfit
