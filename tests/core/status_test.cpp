#include "bodyfit/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace bodyfit {
namespace {

TEST(ErrorCodeNameTest, EveryCodeHasItsStableName) {
  // These strings cross into JavaScript as BodyfitError.code: changing one breaks callers.
  const std::vector<std::pair<ErrorCode, std::string>> expected = {
      {ErrorCode::kOk, "Ok"},
      {ErrorCode::kInvalidArgument, "InvalidArgument"},
      {ErrorCode::kMeasurementOutOfRange, "MeasurementOutOfRange"},
      {ErrorCode::kModelFormat, "ModelFormat"},
      {ErrorCode::kModelVersion, "ModelVersion"},
      {ErrorCode::kNoIntersection, "NoIntersection"},
      {ErrorCode::kOptimizationFailed, "OptimizationFailed"},
      {ErrorCode::kTopology, "Topology"},
      {ErrorCode::kIo, "Io"},
      {ErrorCode::kCancelled, "Cancelled"},
      {ErrorCode::kSizeChart, "SizeChart"},
  };
  for (const auto& [code, name] : expected) EXPECT_EQ(errorCodeName(code), name);
  // The list above must stay exhaustive: kSizeChart is the last enumerator.
  EXPECT_EQ(static_cast<int>(ErrorCode::kSizeChart) + 1, static_cast<int>(expected.size()));
}

TEST(StatusTest, DefaultIsOk) {
  const Status status;
  EXPECT_TRUE(status.isOk());
  EXPECT_EQ(status.code(), ErrorCode::kOk);
  EXPECT_EQ(status.message(), "");
  EXPECT_EQ(status.toString(), "Ok");
  EXPECT_TRUE(Status::ok().isOk());
}

TEST(StatusTest, ErrorCarriesCodeAndMessage) {
  const Status status(ErrorCode::kTopology, "mesh is open");
  EXPECT_FALSE(status.isOk());
  EXPECT_EQ(status.code(), ErrorCode::kTopology);
  EXPECT_EQ(status.message(), "mesh is open");
  EXPECT_EQ(status.toString(), "Topology: mesh is open");
}

TEST(ResultTest, HoldsAValue) {
  const Result<std::string> result(std::string("waist"));
  ASSERT_TRUE(result.isOk());
  EXPECT_EQ(result.value(), "waist");
  EXPECT_TRUE(result.status().isOk());
}

TEST(ResultTest, HoldsAnError) {
  const Result<int> result(Status(ErrorCode::kMeasurementOutOfRange, "waist 9000 mm"));
  EXPECT_FALSE(result.isOk());
  EXPECT_EQ(result.status().code(), ErrorCode::kMeasurementOutOfRange);
  EXPECT_EQ(result.status().message(), "waist 9000 mm");
}

TEST(ResultTest, ValueCanBeMutatedAndMovedOut) {
  Result<std::unique_ptr<int>> result(std::make_unique<int>(7));
  ASSERT_TRUE(result.isOk());
  *result.value() = 8;
  const std::unique_ptr<int> owned = std::move(result).value();
  ASSERT_NE(owned, nullptr);
  EXPECT_EQ(*owned, 8);
}

Status failIf(bool fail, int* evaluations) {
  ++*evaluations;
  if (fail) return Status(ErrorCode::kInvalidArgument, "asked to fail");
  return Status::ok();
}

Status twoSteps(bool failFirst, bool failSecond, int* evaluations, bool* reachedEnd) {
  BODYFIT_RETURN_IF_ERROR(failIf(failFirst, evaluations));
  BODYFIT_RETURN_IF_ERROR(failIf(failSecond, evaluations));
  *reachedEnd = true;
  return Status::ok();
}

TEST(MacroTest, ReturnIfErrorPassesOkThrough) {
  int evaluations = 0;
  bool reachedEnd = false;
  EXPECT_TRUE(twoSteps(false, false, &evaluations, &reachedEnd).isOk());
  EXPECT_EQ(evaluations, 2);
  EXPECT_TRUE(reachedEnd);
}

TEST(MacroTest, ReturnIfErrorReturnsTheFirstError) {
  int evaluations = 0;
  bool reachedEnd = false;
  const Status status = twoSteps(true, false, &evaluations, &reachedEnd);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(status.message(), "asked to fail");
  EXPECT_EQ(evaluations, 1);  // the expression runs once, and nothing after the failure
  EXPECT_FALSE(reachedEnd);
}

Result<int> parsePositive(int value, int* evaluations) {
  ++*evaluations;
  if (value <= 0) return Status(ErrorCode::kMeasurementOutOfRange, "not positive");
  return value;
}

Result<int> sumOfPositives(int a, int b, int* evaluations) {
  // Two uses in one scope: the macro's hidden temporaries must not collide.
  BODYFIT_ASSIGN_OR_RETURN(const int first, parsePositive(a, evaluations));
  int second = 0;
  BODYFIT_ASSIGN_OR_RETURN(second, parsePositive(b, evaluations));
  return first + second;
}

TEST(MacroTest, AssignOrReturnAssignsValues) {
  int evaluations = 0;
  const Result<int> sum = sumOfPositives(2, 3, &evaluations);
  ASSERT_TRUE(sum.isOk());
  EXPECT_EQ(sum.value(), 5);
  EXPECT_EQ(evaluations, 2);
}

TEST(MacroTest, AssignOrReturnReturnsTheError) {
  int evaluations = 0;
  const Result<int> sum = sumOfPositives(-1, 3, &evaluations);
  EXPECT_FALSE(sum.isOk());
  EXPECT_EQ(sum.status().code(), ErrorCode::kMeasurementOutOfRange);
  EXPECT_EQ(evaluations, 1);

  evaluations = 0;
  const Result<int> second = sumOfPositives(1, 0, &evaluations);
  EXPECT_EQ(second.status().message(), "not positive");
  EXPECT_EQ(evaluations, 2);
}

Status consumeMoveOnly(bool fail, int* out) {
  auto make = [fail]() -> Result<std::unique_ptr<int>> {
    if (fail) return Status(ErrorCode::kModelFormat, "truncated");
    return std::make_unique<int>(42);
  };
  BODYFIT_ASSIGN_OR_RETURN(std::unique_ptr<int> value, make());
  *out = *value;
  return Status::ok();
}

TEST(MacroTest, AssignOrReturnMovesMoveOnlyValues) {
  int out = 0;
  EXPECT_TRUE(consumeMoveOnly(false, &out).isOk());
  EXPECT_EQ(out, 42);
  const Status status = consumeMoveOnly(true, &out);
  EXPECT_EQ(status.code(), ErrorCode::kModelFormat);
  EXPECT_EQ(status.toString(), "ModelFormat: truncated");
}

}  // namespace
}  // namespace bodyfit
