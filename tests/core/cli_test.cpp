// The bodyfit CLI as a user runs it: exit codes, messages, and the files it writes.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "bodyfit/halfedge.h"
#include "core/cli_run.h"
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
