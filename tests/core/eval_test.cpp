// `bodyfit eval` (tools/eval/eval.h): the least-squares baseline, and a small report on the
// hand-made ANSUR look-alike CSVs whose figures do not depend on the thread count.
#include "eval/eval.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "io/file_io.h"

namespace bodyfit {
namespace {

TEST(EvalLeastSquares, RecoversAnExactLinearRelation) {
  std::vector<std::vector<double>> x;
  std::vector<double> y;
  for (int i = 0; i < 20; ++i) {
    const double a = i * 1.5 - 3, b = (i * i) % 7;
    x.push_back({a, b});
    y.push_back(4 + 2 * a - 0.5 * b);
  }
  const std::vector<double> c = eval::leastSquares(x, y);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_NEAR(c[0], 4, 1e-9);
  EXPECT_NEAR(c[1], 2, 1e-9);
  EXPECT_NEAR(c[2], -0.5, 1e-9);
}

std::string modelPath(const std::string& sex) {
  if (const char* dir = std::getenv("BODYFIT_MODEL_DIR"))
    return std::string(dir) + "/" + sex + ".bfmodel";
  return std::string(BODYFIT_DATA_DIR) + "/models/" + sex + ".bfmodel";
}

TEST(Eval, ReportDoesNotDependOnTheThreadCount) {
  auto bytes = io::readFile(modelPath("male"));
  ASSERT_TRUE(bytes.isOk()) << bytes.status().toString();
  auto model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
  ASSERT_TRUE(model.isOk()) << model.status().toString();
  eval::EvalOptions options;
  options.ansurDir = BODYFIT_FIXTURES_DIR "/ansur_mini";
  options.heldOut = eval::HeldOutSource::kNone;
  options.timingSubjects = 0;
  options.checkIntersections = false;
  std::vector<nlohmann::json> reports;
  for (int threads : {1, 2}) {
    options.threads = threads;
    auto r = eval::evaluate({{"male.bfmodel", &model.value()}}, options);
    ASSERT_TRUE(r.isOk()) << r.status().toString();
    EXPECT_NE(r.value().markdown.find("## male"), std::string::npos);
    EXPECT_NE(r.value().markdown.find("least squares"), std::string::npos);
    nlohmann::json j = nlohmann::json::parse(r.value().json);
    ASSERT_EQ(j["models"].size(), 1u);
    const auto& m = j["models"][0];
    EXPECT_EQ(m["sex"], "male");
    EXPECT_GE(m["ansur"]["subjects"].get<int>(), 1);
    EXPECT_EQ(m["few_inputs"].size(), 2u);
    // The look-alike subjects are made up: a failed estimate is listed with its error.
    EXPECT_EQ(m["ansur"]["fidelity"]["failed"].get<std::size_t>(),
              m["ansur"]["validity"]["failed"].size());
    j["models"][0].erase("timing_ms");
    reports.push_back(j);
  }
  EXPECT_EQ(reports[0], reports[1]);
}

TEST(Eval, BadOptionsAreInvalidArgument) {
  eval::EvalOptions options;
  EXPECT_EQ(eval::evaluate({}, options).status().code(), ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace bodyfit
