// The sizing commands as a user runs them, and the committed sizing data: the example charts and
// sizing files are what the tools write, every chart loads, and the evaluation runs end to end.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bodyfit/sizing.h"
#include "core/cli_run.h"

namespace bodyfit {
namespace {

namespace fs = std::filesystem;
using bodyfit::testing::CliRun;
using bodyfit::testing::runCli;

const std::string kData = BODYFIT_DATA_DIR;

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string tempDir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::create_directories(dir);
  return dir.string();
}

SizingModel sizing(const std::string& sex) {
  Result<SizingModel> m = SizingModel::fromJson(readFile(kData + "/sizing/" + sex + ".json"));
  EXPECT_TRUE(m.isOk()) << m.status().toString();
  return std::move(m).value();
}

TEST(SizingData, CommittedChartsAreWhatTheToolWritesAndAllLoad) {
  const std::string out = tempDir("size-charts");
  const CliRun run = runCli("size-charts --ansur " + kData + "/ansur2 --out-dir " + out);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  int built = 0;
  for (const auto& entry : fs::directory_iterator(out)) {
    ++built;
    EXPECT_EQ(readFile(entry.path().string()),
              readFile(kData + "/size-charts/" + entry.path().filename().string()))
        << entry.path().filename() << " differs: rerun bodyfit size-charts";
  }
  EXPECT_EQ(built, 4);
  const SizingModel female = sizing("female"), male = sizing("male");
  int charts = 0;
  for (const auto& entry : fs::directory_iterator(kData + "/size-charts")) {
    const std::string text = readFile(entry.path().string());
    const bool isMale = nlohmann::json::parse(text)["sex"] == "male";
    Result<SizeChart> chart = parseSizeChart(text, isMale ? male : female);
    ASSERT_TRUE(chart.isOk()) << entry.path() << ": " << chart.status().toString();
    EXPECT_GE(chart.value().sizes.size(), 5u) << entry.path();
    ++charts;
  }
  EXPECT_EQ(charts, 5);
}

TEST(SizingData, SizingFilesAreWhatTheToolWrites) {
  for (const char* sex : {"female", "male"}) {
    const std::string out = tempDir("sizing") + "/" + sex + ".json";
    const CliRun run =
        runCli("sizing --model " + kData + "/models/" + sex + ".bfmodel --out " + out);
    ASSERT_EQ(run.exitCode, 0) << run.output;
    EXPECT_EQ(readFile(out), readFile(kData + "/sizing/" + sex + ".json")) << sex;
    EXPECT_LT(readFile(out).size(), 16000u);
  }
}

TEST(SizeCommand, RecommendsFromASizingFileOrTheModelAlike) {
  const std::string in = tempDir("size") + "/in.json";
  std::ofstream(in) << R"({"stature": 1640, "body_mass": 62, "chest_circumference": 915})";
  const std::string chart = kData + "/size-charts/womens-tops.json";
  const CliRun fromFile = runCli(
      "size --chart " + chart + " --sizing " + kData + "/sizing/female.json --measurements " + in,
      false);
  ASSERT_EQ(fromFile.exitCode, 0) << fromFile.output;
  const CliRun fromModel = runCli(
      "size --chart " + chart + " --model " + kData + "/models/female.bfmodel --measurements " + in,
      false);
  ASSERT_EQ(fromModel.exitCode, 0) << fromModel.output;
  EXPECT_EQ(fromFile.output, fromModel.output);
  const nlohmann::json r = nlohmann::json::parse(fromFile.output);
  EXPECT_EQ(r["best"], "90");  // a 91.5 cm bust lies in 88-92 (labelled by its centre)
  double sum = 0;
  for (const auto& s : r["sizes"]) sum += s["probability"].get<double>();
  EXPECT_NEAR(sum, 1, 1e-3);
  EXPECT_FALSE(r["askNext"].empty());
  EXPECT_NE(r["posterior"]["hip_circumference"]["sd"].get<double>(), 0);

  const CliRun tight = runCli("size --chart " + chart + " --sizing " + kData +
                                  "/sizing/female.json --fit tight --measurements " + in,
                              false);
  ASSERT_EQ(tight.exitCode, 0);
  const CliRun bad = runCli("size --chart " + chart + " --sizing " + kData +
                            "/sizing/female.json --fit snug --measurements " + in);
  EXPECT_EQ(bad.exitCode, 1);
  EXPECT_NE(bad.output.find("fit preference 'snug'"), std::string::npos) << bad.output;
  const CliRun male = runCli("size --chart " + kData + "/size-charts/mens-shirts.json --sizing " +
                             kData + "/sizing/female.json --measurements " + in);
  EXPECT_EQ(male.exitCode, 1);
  EXPECT_NE(male.output.find("InvalidArgument: the chart is for male bodies, the sizing model is "
                             "female"),
            std::string::npos)
      << male.output;
}

TEST(EvalSizing, WritesTheReport) {
  const std::string out = tempDir("eval-sizing") + "/report";
  const CliRun run = runCli("eval-sizing --max-subjects 40 --threads 2 --ansur " + kData +
                            "/ansur2 --sizing-dir " + kData + "/sizing --charts " + kData +
                            "/size-charts --out " + out);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  const nlohmann::json report = nlohmann::json::parse(readFile(out + ".json"));
  ASSERT_EQ(report.size(), 5u);
  for (const auto& chart : report) {
    EXPECT_EQ(chart["subjects"].get<int>() + chart["skipped"].get<int>(), 40) << chart["file"];
    ASSERT_EQ(chart["sets"].size(), 10u);
    for (const auto& set : chart["sets"]) {
      EXPECT_GE(set["top2"].get<double>(), set["top1"].get<double>());
      EXPECT_GE(set["ece"].get<double>(), 0);
    }
  }
  EXPECT_NE(readFile(out + ".md").find("## Headline"), std::string::npos);
}

}  // namespace
}  // namespace bodyfit
