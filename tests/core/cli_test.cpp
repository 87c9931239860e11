// The bodyfit CLI as a user runs it: exit codes, messages, and the files it writes.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <tuple>

#include "bodyfit/halfedge.h"
#include "cli/args.h"
#include "core/cli_run.h"
#include "io/file_io.h"
#include "io/obj_io.h"

namespace bodyfit {
namespace {

using bodyfit::testing::CliRun;
using bodyfit::testing::runCli;

std::string tempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / name).string();
}

TEST(Cli, HelpListsTheCommands) {
  const CliRun run = runCli("--help");
  EXPECT_EQ(run.exitCode, 0);
  for (const char* word : {"template", "body", "--set", "import-makehuman", "sliders"})
    EXPECT_NE(run.output.find(word), std::string::npos) << word;
  EXPECT_EQ(runCli("").exitCode, 2);
  EXPECT_EQ(runCli("frobnicate").exitCode, 2);
}

TEST(Cli, TemplateWritesTheBodyTemplate) {
  const std::string out = tempPath("template.obj");
  const CliRun run = runCli("template --out " + out);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  auto mesh = io::readObj(out);
  ASSERT_TRUE(mesh.isOk()) << mesh.status().toString();
  EXPECT_EQ(mesh.value().vertexCount(), 13380u);
  EXPECT_EQ(mesh.value().triangleCount(), 26756u);
  EXPECT_NEAR(boundingBox(mesh.value()).min.y(), 0.0, 1e-3);
  auto he = HalfedgeMesh::build(mesh.value());
  ASSERT_TRUE(he.isOk());
  EXPECT_TRUE(he.value().validate().isOk());
}

TEST(Cli, BodyAppliesTheSliders) {
  const std::string tall = tempPath("tall.obj"), base = tempPath("base.obj");
  ASSERT_EQ(runCli("body --set gender=1,height=0.7,measure-waist=-0.3 --out " + tall).exitCode, 0);
  ASSERT_EQ(runCli("body --out " + base).exitCode, 0);
  auto a = io::readObj(tall), b = io::readObj(base);
  ASSERT_TRUE(a.isOk() && b.isOk());
  EXPECT_GT(boundingBox(a.value()).size().y(), boundingBox(b.value()).size().y() + 50);
}

TEST(Cli, BadSlidersAreClearErrors) {
  CliRun run = runCli("body --set wasit=0.3 --out " + tempPath("x.obj"));
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("InvalidArgument"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("measure-waist [-1, 1]"), std::string::npos) << run.output;
  run = runCli("body --set height=3 --out " + tempPath("x.obj"));
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("[0, 1]"), std::string::npos) << run.output;
  run = runCli("body --set height=tall --out " + tempPath("x.obj"));
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("not a number"), std::string::npos) << run.output;
  run = runCli("body --set height=0.5");
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("--out"), std::string::npos);
  run = runCli("template --out " + tempPath("t.obj") + " --basis /nonexistent.bin");
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("/nonexistent.bin"), std::string::npos);
}

TEST(Cli, SlidersPrintsJson) {
  const CliRun run = runCli("sliders");
  ASSERT_EQ(run.exitCode, 0);
  EXPECT_NE(run.output.find("\"measure-waist\""), std::string::npos);
  EXPECT_NE(run.output.find("\"gender\""), std::string::npos);
}

}  // namespace
}  // namespace bodyfit

namespace bodyfit {
namespace {

TEST(Cli, MeasurePrintsEveryMeasurementAndExplains) {
  const std::string obj = tempPath("measure_default.obj");
  ASSERT_EQ(runCli("body --out " + obj).exitCode, 0);
  CliRun run = runCli("measure " + obj);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  for (const char* name : {"\"stature\"", "\"waist_circumference\"", "\"body_mass\"",
                           "\"arm_length\"", "\"wrist_circumference\""})
    EXPECT_NE(run.output.find(name), std::string::npos) << name;
  run = runCli("measure --explain " + obj);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  for (const char* key : {"\"value\"", "\"kind\": \"girth\"", "\"points\"", "\"plane\"",
                          "\"origin\"", "\"normal\"", "\"kind\": \"geodesic\""})
    EXPECT_NE(run.output.find(key), std::string::npos) << key;
}

TEST(Cli, MeasureRejectsAnotherTopologyNamingTheExpectedCounts) {
  const CliRun run = runCli("measure " BODYFIT_FIXTURES_DIR "/cube_quads.obj");
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("13380 vertices"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("26756 triangles"), std::string::npos) << run.output;
  EXPECT_EQ(runCli("measure").exitCode, 1);
}

}  // namespace
}  // namespace bodyfit

namespace bodyfit {
namespace {

constexpr const char* kTinyUsage = R"(tiny: a test

commands:
  greet NAME [--loud] [--times N]
        greet NAME; with --loud in capitals
  greet --file F
        greet everyone in F
  quiet

options:
  -h, --help    this text
)";

Result<cli::Args> parseTiny(std::vector<std::string> words) {
  std::vector<char*> argv = {const_cast<char*>("tiny")};
  for (std::string& w : words) argv.push_back(w.data());
  return cli::parseArgs(static_cast<int>(argv.size()), argv.data(), kTinyUsage);
}

TEST(CliArgs, EachCommandTakesTheOptionsItsUsageShows) {
  const auto commands = cli::commandsInUsage(kTinyUsage);
  ASSERT_EQ(commands.size(), 2u);
  const std::set<std::string> greet = {"loud", "times", "file", "help"};
  EXPECT_EQ(commands.at("greet").names, greet);
  EXPECT_EQ(commands.at("greet").flags, (std::set<std::string>{"loud", "help"}));
  EXPECT_EQ(commands.at("quiet").names, std::set<std::string>{"help"});

  auto args = parseTiny({"greet", "--loud", "ann", "--times", "2"});
  ASSERT_TRUE(args.isOk()) << args.status().toString();
  EXPECT_EQ(args.value().command, "greet");
  EXPECT_TRUE(args.value().has("loud"));
  EXPECT_EQ(args.value().get("times"), "2");
  EXPECT_EQ(args.value().positional, std::vector<std::string>{"ann"});
  EXPECT_TRUE(parseTiny({"quiet", "--help"}).isOk());
  // A command the usage does not list is left to the caller to report.
  EXPECT_TRUE(parseTiny({"shout", "--anything", "1"}).isOk());
}

TEST(CliArgs, AnOptionTheCommandDoesNotShowIsAnError) {
  auto args = parseTiny({"quiet", "--times", "2"});
  ASSERT_FALSE(args.isOk());
  EXPECT_EQ(args.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(args.status().message().find("unknown option --times"), std::string::npos)
      << args.status().message();
  EXPECT_NE(args.status().message().find("bodyfit quiet takes --help"), std::string::npos)
      << args.status().message();
  args = parseTiny({"greet", "ann", "--bogus", "1", "--wrong", "2"});
  ASSERT_FALSE(args.isOk());
  EXPECT_NE(args.status().message().find("unknown options --bogus, --wrong"), std::string::npos)
      << args.status().message();
  args = parseTiny({"greet", "ann", "--times"});
  ASSERT_FALSE(args.isOk());
  EXPECT_NE(args.status().message().find("--times needs a value"), std::string::npos);
}

// Every command the help lists, the sizing ones too, refuses an option it does not take.
TEST(Cli, EveryCommandRejectsAnUnknownOption) {
  const CliRun help = runCli("--help");
  ASSERT_EQ(help.exitCode, 0);
  const auto commands = cli::commandsInUsage(help.output);
  EXPECT_GE(commands.size(), 13u);
  for (const auto& [command, options] : commands) {
    const CliRun run = runCli(command + " --bogus 1 " + tempPath("unused.obj"));
    EXPECT_EQ(run.exitCode, 1) << command << ": " << run.output;
    EXPECT_NE(run.output.find("unknown option --bogus"), std::string::npos)
        << command << ": " << run.output;
  }
  const CliRun measure = runCli("measure --bogus 1 body.obj");
  EXPECT_EQ(measure.exitCode, 1);
  EXPECT_NE(measure.output.find("bodyfit measure: InvalidArgument: unknown option --bogus"),
            std::string::npos)
      << measure.output;
}

std::string modelPath(const std::string& sex) {
  if (const char* dir = std::getenv("BODYFIT_MODEL_DIR"))
    return std::string(dir) + "/" + sex + ".bfmodel";
  return std::string(BODYFIT_DATA_DIR) + "/models/" + sex + ".bfmodel";
}

double jsonNumber(const std::string& text, const char* key) {
  return nlohmann::json::parse(text).at(key).get<double>();
}

// A body `estimate` made for a mass weighs that mass when `measure` uses the same model (its
// calibrated density); the template's definitions and default density do not.
TEST(Cli, MeasureWithTheModelGivesBackTheEstimatedBody) {
  const std::string in = tempPath("round_trip.json"), obj = tempPath("round_trip.obj"),
                    report = tempPath("round_trip_report.json");
  std::FILE* f = std::fopen(in.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs(R"({"stature": 1640, "body_mass": 55.3, "waist_circumference": 700})", f);
  std::fclose(f);
  const std::string model = modelPath("female");
  CliRun run = runCli("estimate --model " + model + " --measurements " + in + " --out " + obj +
                      " --report " + report);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  run = runCli("measure --model " + model + " " + obj, false);
  ASSERT_EQ(run.exitCode, 0) << run.output;
  auto reportText = io::readTextFile(report);
  ASSERT_TRUE(reportText.isOk()) << reportText.status().toString();
  const std::string achieved = nlohmann::json::parse(reportText.value()).at("achieved").dump();
  // What estimate measured on the body (the OBJ keeps 9 digits), within the ISO allowances of
  // what was asked for (body_mass 1 kg, stature 4 mm, waist 9 mm).
  for (const auto& [name, requested, allowance] :
       {std::tuple<const char*, double, double>{"body_mass", 55.3, 1.0},
        {"stature", 1640, 4},
        {"waist_circumference", 700, 9}}) {
    const double measured = jsonNumber(run.output, name);
    EXPECT_NEAR(measured, jsonNumber(achieved, name), name == std::string("body_mass") ? 0.01 : 0.1)
        << name << ": " << run.output;
    EXPECT_NEAR(measured, requested, allowance) << name;
  }

  run = runCli("measure --model " + model + " --definitions x.json " + obj);
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("not both"), std::string::npos) << run.output;
  run = runCli("measure --model /nonexistent.bfmodel " + obj);
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("/nonexistent.bfmodel"), std::string::npos) << run.output;
}

// A wild value in an error message reads as a number, not as hundreds of digits.
TEST(Cli, AWildValueInAnErrorIsShort) {
  const std::string in = tempPath("wild.json");
  std::FILE* f = std::fopen(in.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs(R"({"stature": 1e308})", f);
  std::fclose(f);
  const CliRun run = runCli("estimate --model " + modelPath("female") + " --measurements " + in +
                            " --out " + tempPath("wild.obj"));
  EXPECT_EQ(run.exitCode, 1);
  EXPECT_NE(run.output.find("stature = 1e+308"), std::string::npos) << run.output;
  EXPECT_LT(run.output.size(), 300u) << run.output;
}

}  // namespace
}  // namespace bodyfit
