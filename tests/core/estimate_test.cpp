// Estimation (bodyfit/estimate.h) against the shipped default models: the linear prediction with
// all measurements equals the full-set regression, subsets, the two refinement stages, extreme
// but possible requests (a plausible body and a warning per unmet measurement), impossible
// requests (typed errors naming the field and the range), validity (finite, no new
// self-intersections, smooth), cancellation and determinism. Tolerances only, no wall-clock
// limits.
#include "bodyfit/estimate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <thread>

#include "bodyfit/self_intersection.h"
#include "fit/tuning.h"
#include "io/file_io.h"
#include "population/self_intersection.h"

namespace bodyfit {
namespace {

// data/models/<sex>.bfmodel; BODYFIT_MODEL_DIR overrides (e.g. a freshly built model).
std::string modelPath(const std::string& sex) {
  if (const char* dir = std::getenv("BODYFIT_MODEL_DIR"))
    return std::string(dir) + "/" + sex + ".bfmodel";
  return std::string(BODYFIT_DATA_DIR) + "/models/" + sex + ".bfmodel";
}

struct Fixture {
  ShapeModel model;
  Estimator estimator;
  population::SelfIntersectionChecker checker;
};

const Fixture& fixture(const std::string& sex) {
  static std::map<std::string, std::unique_ptr<Fixture>> cache;
  auto it = cache.find(sex);
  if (it != cache.end()) return *it->second;
  const std::string path = modelPath(sex);
  auto bytes = io::readFile(path);
  if (!bytes.isOk()) {
    ADD_FAILURE() << bytes.status().toString();
    std::abort();
  }
  auto model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
  if (!model.isOk()) {
    ADD_FAILURE() << path << ": " << model.status().toString();
    std::abort();
  }
  auto estimator = Estimator::create(model.value());
  auto checker = population::SelfIntersectionChecker::create(model.value().meanMesh(),
                                                             model.value().definitions());
  if (!estimator.isOk() || !checker.isOk()) {
    ADD_FAILURE() << "fixture for " << path;
    std::abort();
  }
  auto f = std::make_unique<Fixture>(
      Fixture{model.value(), std::move(estimator.value()), std::move(checker.value())});
  return *cache.emplace(sex, std::move(f)).first->second;
}

const char* const kSexes[] = {"female", "male"};

// The measurements of a body of the model: weights `sd` standard deviations along component k.
MeasurementValues bodyValues(const Fixture& f, int k = 0, double sd = 0) {
  Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(f.model.components()));
  w[k] = sd * std::sqrt(f.model.variances()[k]);
  const Mesh body = f.model.reconstruct(w);
  Measurer measurer = Measurer::create(f.model.meanMesh(), f.model.definitions()).value();
  const std::vector<double> v = measurer.measure(body).value();
  const std::vector<std::string> names = f.model.measurementNames();
  MeasurementValues out;
  for (std::size_t i = 0; i < names.size(); ++i) out[names[i]] = v[i];
  return out;
}

MeasurementValues subset(const MeasurementValues& all, const std::vector<std::string>& names) {
  MeasurementValues out;
  for (const std::string& n : names) out[n] = all.at(n);
  return out;
}

bool finite(const Mesh& m) {
  for (float p : m.positions)
    if (!std::isfinite(p)) return false;
  return true;
}

double allowance(const Fixture& f, const std::string& name) {
  return f.model.definitions().measurements[f.model.measurementIndex(name)].allowanceMm;
}

const std::vector<std::string> kFive = {"stature", "body_mass", "chest_circumference",
                                        "waist_circumference", "hip_circumference"};

TEST(Estimate, AllGivenLinearEqualsTheFullRegression) {
  for (const char* sex : kSexes) {
    const Fixture& f = fixture(sex);
    for (double sd : {0.0, 1.5, -2.0}) {
      const MeasurementValues values = bodyValues(f, 0, sd);
      EstimateOptions options;
      options.stages = EstimateStages::kLinear;
      auto e = f.estimator.estimate(values, options);
      ASSERT_TRUE(e.isOk()) << e.status().toString();
      Eigen::VectorXd p(static_cast<Eigen::Index>(f.model.measurementCount()));
      const std::vector<std::string> names = f.model.measurementNames();
      for (std::size_t i = 0; i < names.size(); ++i) p[i] = values.at(names[i]);
      const Mesh expected = f.model.reconstruct(f.model.regress(p));
      ASSERT_EQ(e.value().mesh.positions.size(), expected.positions.size());
      double worst = 0;
      for (std::size_t i = 0; i < expected.positions.size(); ++i)
        worst = std::max(
            worst, std::abs(double(e.value().mesh.positions[i]) - double(expected.positions[i])));
      EXPECT_LT(worst, 1e-3) << sex << " sd " << sd << ": mm";
      EXPECT_TRUE(e.value().predicted.empty());
      EXPECT_EQ(e.value().requested.size(), names.size());
      EXPECT_EQ(e.value().achieved.size(), names.size());
    }
  }
}

TEST(Estimate, SubsetsPredictTheRestWithShrinkingSpread) {
  const Fixture& f = fixture("female");
  const MeasurementValues all = bodyValues(f, 1, 1.0);
  EstimateOptions linear;
  linear.stages = EstimateStages::kLinear;
  auto one = f.estimator.estimate(subset(all, {"stature"}), linear);
  auto two = f.estimator.estimate(subset(all, {"stature", "body_mass"}), linear);
  auto five = f.estimator.estimate(subset(all, kFive), linear);
  ASSERT_TRUE(one.isOk() && two.isOk() && five.isOk());
  EXPECT_EQ(one.value().predicted.size(), f.model.measurementCount() - 1);
  EXPECT_EQ(five.value().predicted.size(), f.model.measurementCount() - 5);
  for (const auto& [name, p] : five.value().predicted) {
    ASSERT_TRUE(std::isfinite(p.mean) && std::isfinite(p.sd)) << name;
    EXPECT_GT(p.sd, 0) << name;
    // Conditioning on more measurements never widens a Gaussian's marginal.
    EXPECT_LE(p.sd, two.value().predicted.at(name).sd * (1 + 1e-9)) << name;
    EXPECT_LE(two.value().predicted.at(name).sd, one.value().predicted.at(name).sd * (1 + 1e-9))
        << name;
    // The body of the model's own measurements is predicted within a few spreads.
    EXPECT_LT(std::abs(p.mean - all.at(name)), 4 * p.sd + 1) << name;
  }
  for (const std::string& name : kFive) EXPECT_EQ(five.value().predicted.count(name), 0u);
}

TEST(Estimate, StagesMeetTheGivenMeasurementsAndLeaveTheRestFree) {
  for (const char* sex : kSexes) {
    const Fixture& f = fixture(sex);
    MeasurementValues values = subset(bodyValues(f, 2, 1.0), kFive);
    values["waist_circumference"] += 40;  // off the model's own correlations
    values["hip_circumference"] -= 20;
    double previousWorst = std::numeric_limits<double>::infinity();
    for (EstimateStages stages :
         {EstimateStages::kLinear, EstimateStages::kPca, EstimateStages::kFull}) {
      EstimateOptions options;
      options.stages = stages;
      auto e = f.estimator.estimate(values, options);
      ASSERT_TRUE(e.isOk()) << e.status().toString();
      ASSERT_TRUE(finite(e.value().mesh));
      double worst = 0;
      for (const auto& [name, target] : values)
        worst =
            std::max(worst, std::abs(e.value().achieved.at(name) - target) / allowance(f, name));
      EXPECT_LE(worst, previousWorst * 1.05 + 0.05) << sex << " " << estimateStagesName(stages);
      previousWorst = worst;
      if (stages == EstimateStages::kFull) {
        EXPECT_TRUE(e.value().converged) << sex;
        EXPECT_LE(worst, 1.0) << sex;
        EXPECT_TRUE(e.value().warnings.empty()) << sex << ": " << e.value().warnings.front();
        EXPECT_GE(e.value().refineIterations, 0);
        EXPECT_GT(e.value().timings.fullMs, 0);
      }
      if (stages != EstimateStages::kLinear) EXPECT_GT(e.value().pcaIterations, 0);
    }
  }
}

// The first full estimate of an Estimator factors stage 2's smoothness prior; that one-time work
// is reported as prepareMs and left out of fullMs, so stage times compare across estimates.
TEST(Estimate, TheFirstFullEstimateReportsItsOneTimePreparationApart) {
  const Fixture& f = fixture("female");
  auto estimator = Estimator::create(f.model);
  ASSERT_TRUE(estimator.isOk());
  const MeasurementValues values = subset(bodyValues(f, 2, 1.0), kFive);
  EstimateOptions linear;
  linear.stages = EstimateStages::kLinear;
  auto first = estimator.value().estimate(values, linear);
  ASSERT_TRUE(first.isOk());
  EXPECT_EQ(first.value().timings.prepareMs, 0) << "a linear estimate needs no stage 2 prior";
  auto full = estimator.value().estimate(values, EstimateOptions{});
  auto again = estimator.value().estimate(values, EstimateOptions{});
  ASSERT_TRUE(full.isOk() && again.isOk());
  EXPECT_GT(full.value().timings.prepareMs, 0);
  EXPECT_GT(full.value().timings.fullMs, 0);
  EXPECT_EQ(again.value().timings.prepareMs, 0);
  EXPECT_EQ(full.value().mesh.positions, again.value().mesh.positions);
}

TEST(Estimate, AllMeasurementsOfAPlausibleBodyAreMetSmoothlyWithoutNewIntersections) {
  for (const char* sex : kSexes) {
    const Fixture& f = fixture(sex);
    MeasurementValues values = bodyValues(f, 3, -1.0);
    values["chest_circumference"] += 25;
    values["thigh_circumference"] -= 10;
    values["stature"] += 15;
    EstimateOptions options;
    options.keepStages = true;
    auto e = f.estimator.estimate(values, options);
    ASSERT_TRUE(e.isOk()) << e.status().toString();
    const Estimate& est = e.value();
    ASSERT_EQ(est.stageBodies.size(), 3u);
    for (const StageBody& s : est.stageBodies) {
      ASSERT_TRUE(finite(s.mesh));
      ASSERT_EQ(s.values.size(), f.model.measurementCount());
    }
    std::size_t met = 0;
    for (const auto& [name, target] : values)
      if (std::abs(est.achieved.at(name) - target) <= allowance(f, name)) ++met;
    // Every measurement at once: each kinked geodesic may fall short (docs/stage2.md), the rest
    // are met.
    EXPECT_GE(met, values.size() - 2) << sex;
    EXPECT_EQ(est.warnings.size(), values.size() - met) << sex;
    const DisplacementStats& d = est.refineDisplacement;
    // Smooth: no point spikes (relative to the largest move; sub-millimetre moves are noise).
    EXPECT_LE(d.maxLaplacianMm, 0.25 * d.maxMm + 0.5) << sex;
    EXPECT_LE(d.maxEdgeDifferenceMm, 0.6 * d.maxMm + 0.5) << sex;
    const auto before = f.checker.check(est.stageBodies.front().mesh);
    const auto after = f.checker.check(est.mesh);
    EXPECT_LE(after.intersecting, before.intersecting) << sex;
    EXPECT_LE(after.armInside, before.armInside) << sex;
    EXPECT_LE(after.midlineDepthMm, before.midlineDepthMm + 0.5) << sex;
  }
}

// Each requested measurement further than its allowance has one warning naming it and the gap.
void expectWarningsMatch(const Fixture& f, const Estimate& e) {
  std::size_t unmet = 0;
  for (const auto& [name, target] : e.requested) {
    const double error = e.achieved.at(name) - target;
    bool named = false;
    for (const std::string& w : e.warnings)
      if (w.rfind(name + " could not be met", 0) == 0) {
        named = true;
        char gap[32];
        std::snprintf(gap, sizeof gap, "%.1f", std::abs(error));
        EXPECT_NE(w.find(gap), std::string::npos) << w;
        EXPECT_NE(w.find(error < 0 ? " less" : " more"), std::string::npos) << w;
      }
    if (std::abs(error) > allowance(f, name)) {
      ++unmet;
      EXPECT_TRUE(named) << name << " is " << error << " off without a warning";
    } else {
      EXPECT_FALSE(named) << name << " met but warned about";
    }
  }
  EXPECT_EQ(e.converged, unmet == 0);
}

TEST(Estimate, ExtremeButPossibleRequestsGiveAPlausibleBodyAndNameWhatIsUnmet) {
  for (const char* sex : kSexes) {
    const Fixture& f = fixture(sex);
    const std::vector<MeasurementValues> requests = {
        {{"stature", 2100}},
        {{"waist_circumference", 1600}},
        {{"stature", 2100}, {"body_mass", 95}},
        {{"stature", 1500}, {"waist_circumference", 1600}, {"body_mass", 150}}};
    for (const MeasurementValues& request : requests) {
      EstimateOptions options;
      options.keepStages = true;
      auto e = f.estimator.estimate(request, options);
      ASSERT_TRUE(e.isOk()) << e.status().toString();
      const Estimate& est = e.value();
      ASSERT_TRUE(finite(est.mesh));
      for (const auto& [name, v] : est.achieved) ASSERT_TRUE(std::isfinite(v)) << name;
      for (const auto& [name, p] : est.predicted)
        ASSERT_TRUE(std::isfinite(p.mean) && std::isfinite(p.sd) && p.sd >= 0) << name;
      expectWarningsMatch(f, est);
      std::string what = sex;
      for (const auto& [n, v] : request) what += " " + n + "=" + std::to_string(v);
      // Plausible: the requested measurements, stature and mass in their documented ranges
      // (unrequested girths are not: on the 1.5 m, 150 kg man the neck plane reads the shoulders,
      // docs/evaluation.md), the PCA weights within the trust region, stage 2 bounded by its
      // own, smooth, and adding no self-intersections to the stage-1 body.
      for (const auto& [name, v] : est.achieved) {
        if (!request.count(name) && name != "stature" && name != "body_mass") continue;
        const PlausibleRange r =
            f.model.plausibleRange(static_cast<std::size_t>(f.model.measurementIndex(name)));
        EXPECT_GE(v, r.min) << what << ": " << name;
        EXPECT_LE(v, r.max) << what << ": " << name;
      }
      EXPECT_LE(est.pcaMahalanobis, fit::Tuning().maxMahalanobis * 1.01) << what;
      EXPECT_LE(est.refineDisplacement.maxMm, 100 + 1e-6);
      EXPECT_LE(est.refineDisplacement.maxLaplacianMm, 0.25 * est.refineDisplacement.maxMm + 0.5)
          << what;
      const auto stage1 = f.checker.check(est.stageBodies[1].mesh);
      const auto after = f.checker.check(est.mesh);
      EXPECT_LE(after.intersecting, stage1.intersecting) << what;
      EXPECT_LE(after.armInside, stage1.armInside) << what;
    }
  }
}

TEST(Estimate, ImpossibleRequestsAreTypedErrorsNamingTheFieldAndRange) {
  const Fixture& f = fixture("male");
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Bad {
    MeasurementValues values;
    ErrorCode code;
    std::vector<std::string> inMessage;
  };
  const std::vector<Bad> bad = {
      {{{"stature", -1700}}, ErrorCode::kMeasurementOutOfRange, {"stature", "[986.0, 2690.0] mm"}},
      {{{"stature", 0}}, ErrorCode::kMeasurementOutOfRange, {"stature", "[986.0, 2690.0]"}},
      {{{"waist_circumference", nan}},
       ErrorCode::kMeasurementOutOfRange,
       {"waist_circumference", "not a number", "[428.0, 1862.0]"}},
      {{{"body_mass", inf}}, ErrorCode::kMeasurementOutOfRange, {"body_mass", "kg", "[25.0"}},
      {{{"hip_circumference", -inf}}, ErrorCode::kMeasurementOutOfRange, {"hip_circumference"}},
      {{{"stature", 3000}}, ErrorCode::kMeasurementOutOfRange, {"stature", "3000.0 mm"}},
      {{{"neck_circumference", 150}}, ErrorCode::kMeasurementOutOfRange, {"neck_circumference"}},
      {{{"stature", 1700}, {"waist", 800}},
       ErrorCode::kInvalidArgument,
       {"'waist'", "waist_circumference"}},
      {{}, ErrorCode::kInvalidArgument, {"no measurements", "stature"}},
  };
  for (const Bad& b : bad) {
    for (EstimateStages stages : {EstimateStages::kLinear, EstimateStages::kFull}) {
      EstimateOptions options;
      options.stages = stages;
      auto e = f.estimator.estimate(b.values, options);
      ASSERT_FALSE(e.isOk());
      EXPECT_EQ(e.status().code(), b.code) << e.status().toString();
      for (const std::string& s : b.inMessage)
        EXPECT_NE(e.status().message().find(s), std::string::npos)
            << "'" << s << "' not in: " << e.status().message();
    }
  }
  // Every catalogue measurement's definition states its range.
  for (const MeasurementDefinition& d : f.model.definitions().measurements) {
    ASSERT_TRUE(d.plausibleRange.has_value()) << d.name;
    EXPECT_LT(d.plausibleRange->min, d.plausibleRange->max);
    EXPECT_GT(d.plausibleRange->min, 0);
  }
  // The limits themselves are accepted, just outside them is not.
  const PlausibleRange r =
      f.model.plausibleRange(static_cast<std::size_t>(f.model.measurementIndex("stature")));
  EXPECT_TRUE(f.estimator.estimate({{"stature", r.max}}, {}).isOk());
  EXPECT_EQ(f.estimator.estimate({{"stature", r.max + 0.5}}).status().code(),
            ErrorCode::kMeasurementOutOfRange);
  EXPECT_EQ(parseStages("quick").status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(parseStages("pca").value(), EstimateStages::kPca);
}

TEST(Estimate, CancelStopsWithCancelledAndProgressSeesEveryStage) {
  const Fixture& f = fixture("female");
  const MeasurementValues values = subset(bodyValues(f), kFive);
  for (const char* stop : {"linear", "pca", "full"}) {
    EstimateOptions options;
    std::vector<std::string> seen;
    options.progress = [&](const char* stage, double) {
      seen.push_back(stage);
      return std::string(stage) != stop;
    };
    auto e = f.estimator.estimate(values, options);
    ASSERT_FALSE(e.isOk()) << stop;
    EXPECT_EQ(e.status().code(), ErrorCode::kCancelled);
    EXPECT_EQ(seen.back(), stop);
  }
  EstimateOptions options;
  std::vector<std::string> seen;
  options.progress = [&](const char* stage, double) {
    if (seen.empty() || seen.back() != stage) seen.push_back(stage);
    return true;
  };
  ASSERT_TRUE(f.estimator.estimate(values, options).isOk());
  EXPECT_EQ(seen, (std::vector<std::string>{"linear", "pca", "full"}));
}

TEST(Estimate, ATinyTimeBudgetStillGivesAFiniteFlaggedBody) {
  const Fixture& f = fixture("male");
  MeasurementValues values = bodyValues(f, 1, -1);
  values["waist_circumference"] += 50;
  EstimateOptions options;
  options.timeBudgetMs = 1e-3;
  auto e = f.estimator.estimate(values, options);
  ASSERT_TRUE(e.isOk()) << e.status().toString();
  EXPECT_TRUE(finite(e.value().mesh));
  expectWarningsMatch(f, e.value());
}

TEST(Estimate, IsDeterministicAndThreadSafe) {
  const Fixture& f = fixture("female");
  MeasurementValues a = bodyValues(f, 0, 1), b = bodyValues(f, 1, -1);
  a["chest_circumference"] += 20;
  b = subset(b, kFive);
  auto serialA = f.estimator.estimate(a), serialB = f.estimator.estimate(b);
  ASSERT_TRUE(serialA.isOk() && serialB.isOk());
  Result<Estimate> threadA = Status(ErrorCode::kInvalidArgument, "not run");
  Result<Estimate> threadB = threadA;
  std::thread ta([&] { threadA = f.estimator.estimate(a); });
  std::thread tb([&] { threadB = f.estimator.estimate(b); });
  ta.join();
  tb.join();
  ASSERT_TRUE(threadA.isOk() && threadB.isOk());
  EXPECT_EQ(threadA.value().mesh.positions, serialA.value().mesh.positions);
  EXPECT_EQ(threadB.value().mesh.positions, serialB.value().mesh.positions);
  EXPECT_EQ(threadA.value().achieved, serialA.value().achieved);
}

// Random bodies of the model (1.5 SD per component) with every measurement moved by ~2 %: real
// measurement vectors are off the model's manifold like this, and some of these bodies cross
// themselves after the first pass. The retry from the mean may only ever help, and it must help
// somewhere (trial 9 of this seed: 408 crossing pairs without it, 0 with it).
TEST(Estimate, BodiesThatStillCrossThemselvesAreRetriedFromTheMean) {
  const Fixture& f = fixture("female");
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  const std::vector<std::string> names = f.model.measurementNames();
  int helped = 0;
  for (int trial = 0; trial < 12; ++trial) {
    Eigen::VectorXd w(static_cast<Eigen::Index>(f.model.components()));
    for (Eigen::Index k = 0; k < w.size(); ++k)
      w[k] = 1.5 * normal(rng) * std::sqrt(f.model.variances()[k]);
    const std::vector<double> v = f.estimator.measurer().measure(f.model.reconstruct(w)).value();
    MeasurementValues values;
    for (std::size_t i = 0; i < names.size(); ++i)
      values[names[i]] = v[i] * (1 + 0.02 * normal(rng));
    fit::Tuning withRetry;
    withRetry.backOffFolds = false;  // the retry alone (the back-off has its own test)
    fit::Tuning once = withRetry;
    once.retryCrossingsFromMean = false;
    auto first = f.estimator.estimate(values, {}, once);
    auto best = f.estimator.estimate(values, {}, withRetry);
    ASSERT_TRUE(first.isOk() && best.isOk()) << trial;
    auto met = [&](const Estimate& e) {
      int n = 0;
      for (const auto& [name, target] : values)
        if (std::abs(e.achieved.at(name) - target) <= allowance(f, name)) ++n;
      return n;
    };
    const Estimate &a = first.value(), &b = best.value();
    EXPECT_FALSE(a.retriedFromMean) << trial;
    EXPECT_LE(b.intersectingPairsAfter, a.intersectingPairsAfter) << trial;
    EXPECT_GE(met(b), met(a)) << trial;
    if (b.retriedFromMean) {
      EXPECT_LT(b.intersectingPairsAfter, a.intersectingPairsAfter) << trial;
      EXPECT_GT(b.timings.pcaMs, a.timings.pcaMs * 0.5) << trial;  // both passes counted
      ++helped;
    } else {
      EXPECT_EQ(b.mesh.positions, a.mesh.positions) << trial;
    }
  }
  EXPECT_GE(helped, 1);
}

// A slim woman (1.67 m, 54.5 kg; every measurement given) whose refined body, after untangling
// and the retry from the mean, still crosses itself more than her linear body does. The
// refinement is held back until the body crosses no more, and the measurements that are then
// missed are reported.
TEST(Estimate, ARefinementThatFoldsTheBodyIsHeldBack) {
  const Fixture& f = fixture("female");
  const MeasurementValues values = {{"ankle_circumference", 215},    {"arm_length", 595},
                                    {"back_waist_length", 435},      {"body_mass", 54.5},
                                    {"calf_circumference", 325},     {"cervicale_height", 1450},
                                    {"chest_circumference", 870},    {"crotch_height", 840},
                                    {"crotch_length", 605},          {"forearm_length", 265},
                                    {"head_circumference", 560},     {"hip_breadth", 295},
                                    {"hip_circumference", 880},      {"knee_height", 475},
                                    {"neck_circumference", 300},     {"shoulder_breadth", 365},
                                    {"shoulder_circumference", 975}, {"stature", 1670},
                                    {"thigh_circumference", 540},    {"upper_arm_length", 335},
                                    {"waist_circumference", 725},    {"waist_height", 1030},
                                    {"wrist_circumference", 150}};
  // Crossing pairs as the estimator counts them: among the triangles outside head, hands, feet.
  const Mesh templateMesh = f.model.meanMesh();
  const std::vector<bool> exempt = trianglesWithAllVertices(
      templateMesh, contactExemptVertices(templateMesh, f.model.definitions()).value());
  std::vector<uint32_t> tested;
  for (uint32_t t = 0; t < exempt.size(); ++t)
    if (!exempt[t]) tested.push_back(t);
  auto pairs = [&](const Mesh& m) { return intersectingTrianglePairsAmong(m, tested).size(); };

  EstimateOptions linearOnly;
  linearOnly.stages = EstimateStages::kLinear;
  const std::size_t linearPairs = pairs(f.estimator.estimate(values, linearOnly).value().mesh);
  fit::Tuning unchecked;
  unchecked.backOffFolds = false;
  auto folded = f.estimator.estimate(values, {}, unchecked);
  auto held = f.estimator.estimate(values);
  ASSERT_TRUE(folded.isOk() && held.isOk());
  const Estimate& a = folded.value();
  const Estimate& b = held.value();
  ASSERT_GT(pairs(a.mesh), linearPairs) << "the case no longer folds: pick another";
  EXPECT_EQ(a.refinementShare, 1);

  EXPECT_GT(b.refinementShare, 0);
  EXPECT_LT(b.refinementShare, 1);
  EXPECT_LE(pairs(b.mesh), linearPairs);
  EXPECT_EQ(pairs(b.mesh), b.intersectingPairsAfter);
  EXPECT_TRUE(finite(b.mesh));
  bool named = false;
  for (const std::string& w : b.warnings) named |= w.find("held at") != std::string::npos;
  EXPECT_TRUE(named);
  expectWarningsMatch(f, b);  // a warning for each request the held-back body misses
  EXPECT_GT(b.refineIterations, a.refineIterations);  // the extra pass is counted
}

}  // namespace
}  // namespace bodyfit
