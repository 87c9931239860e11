// The ANSUR-matched population (tools/population): a reduced run per sex, the self-intersection
// gate and the ANSUR statistics reader.
#include "population/population.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/basis_fixture.h"
#include "io/file_io.h"
#include "population/self_intersection.h"

namespace bodyfit::population {
namespace {

using bodyfit::testing::bodyBasis;

const MeasurementSet& definitions() {
  static const MeasurementSet set = [] {
    auto text = io::readTextFile(std::string(BODYFIT_DATA_DIR) + "/measurements.json");
    auto parsed = MeasurementSet::fromJson(text.isOk() ? text.value() : "");
    if (!parsed.isOk()) {
      ADD_FAILURE() << parsed.status().toString();
      std::abort();
    }
    return parsed.value();
  }();
  return set;
}

const Measurer& measurer() {
  static const Measurer m = [] {
    auto created = Measurer::create(bodyBasis().templateMesh(), definitions());
    if (!created.isOk()) std::abort();
    return std::move(created).value();
  }();
  return m;
}

std::string ansurText() {
  auto text = io::readTextFile(std::string(BODYFIT_DATA_DIR) + "/ansur2_stats.json");
  EXPECT_TRUE(text.isOk());
  return text.isOk() ? text.value() : "";
}

const AnsurStats& stats(const std::string& sex) {
  static std::map<std::string, AnsurStats> cache;
  auto it = cache.find(sex);
  if (it == cache.end()) {
    auto parsed = parseAnsurStats(ansurText(), sex);
    if (!parsed.isOk()) {
      ADD_FAILURE() << parsed.status().toString();
      std::abort();
    }
    it = cache.emplace(sex, parsed.value()).first;
  }
  return it->second;
}

const SelfIntersectionChecker& checker() {
  static const SelfIntersectionChecker c = [] {
    auto created = SelfIntersectionChecker::create(bodyBasis().templateMesh(), definitions());
    if (!created.isOk()) std::abort();
    return std::move(created).value();
  }();
  return c;
}

// The reduced run: few bodies, a small pilot (no warm start), fixed seed.
PopulationOptions reducedOptions(std::size_t n, int threads) {
  PopulationOptions o;
  o.n = n;
  o.seed = 7;
  o.threads = threads;
  o.pilot = 24;
  return o;
}

const Population& population(const std::string& sex) {
  static std::map<std::string, Population> cache;
  auto it = cache.find(sex);
  if (it == cache.end()) {
    auto built = buildPopulation(bodyBasis(), measurer(), stats(sex),
                                 reducedOptions(sex == "female" ? 20 : 12, 2));
    if (!built.isOk()) {
      ADD_FAILURE() << built.status().toString();
      std::abort();
    }
    it = cache.emplace(sex, std::move(built).value()).first;
  }
  return it->second;
}

TEST(AnsurStats, ReadsTheCommittedStatistics) {
  const AnsurStats& f = stats("female");
  EXPECT_EQ(f.names.size(), 24u);
  const int stature = f.indexOf("stature");
  ASSERT_GE(stature, 0);
  EXPECT_NEAR(f.mean[stature], 1628.5, 1.0);
  EXPECT_NEAR(f.sd[stature] * f.sd[stature], f.covariance(stature, stature), 1.0);
  EXPECT_GE(f.indexOf("body_mass"), 0);
  EXPECT_GE(f.indexOf("age"), 0);
}

TEST(AnsurStats, BadInputIsATypedError) {
  EXPECT_EQ(parseAnsurStats("{", "female").status().code(), ErrorCode::kModelFormat);
  EXPECT_EQ(parseAnsurStats("{\"variables\": []}", "female").status().code(),
            ErrorCode::kModelFormat);
  EXPECT_EQ(parseAnsurStats(ansurText(), "other").status().code(), ErrorCode::kInvalidArgument);
}

TEST(SelfIntersection, DefaultBodiesPass) {
  for (const SliderValues& v :
       {SliderValues{}, SliderValues{{"gender", 0.0}}, SliderValues{{"gender", 1.0}}}) {
    auto body = bodyBasis().build(v);
    ASSERT_TRUE(body.isOk());
    const SelfIntersectionReport r = checker().check(body.value());
    EXPECT_FALSE(r.any()) << "flipped " << r.flipped << " midline " << r.midline << " arm "
                          << r.armInside << " pairs " << r.intersecting;
  }
}

// Two triangles through each other, then moved apart; and one sharing a vertex (adjacent, not an
// intersection).
TEST(SelfIntersection, DetectsAConstructedIntersection) {
  Mesh crossing{{0, 0, 0, 10, 0, 0, 0, 10, 0,  //
                 2, 2, -5, 2, 2, 5, 8, 8, 0},
                {0, 1, 2, 3, 4, 5}};
  EXPECT_EQ(SelfIntersectionChecker::intersectingPairs(crossing), 1u);
  Mesh apart = crossing;
  for (int k = 9; k < 18; k += 3) apart.positions[k] += 100;
  EXPECT_EQ(SelfIntersectionChecker::intersectingPairs(apart), 0u);
  Mesh adjacent{{0, 0, 0, 10, 0, 0, 0, 10, 0, 0, 0, 10}, {0, 1, 2, 0, 1, 3}};
  EXPECT_EQ(SelfIntersectionChecker::intersectingPairs(adjacent), 0u);
}

// Fat thighs pushed through each other: the midline check measures it and triangle pairs cross.
TEST(SelfIntersection, DetectsThighsThroughEachOther) {
  auto body = bodyBasis().build({{"gender", 0.0},
                                 {"weight", 1.0},
                                 {"muscle", 0.0},
                                 {"upperleg", 1.0},
                                 {"measure-thighcirc", 1.0},
                                 {"stomach-pregnant", 1.0}});
  ASSERT_TRUE(body.isOk());
  const SelfIntersectionReport r = checker().check(body.value(), /*where=*/true);
  EXPECT_GT(r.midline, 0u);
  EXPECT_GT(r.midlineDepthMm, 2.5);
  EXPECT_GT(r.intersecting, 0u);
  EXPECT_EQ(r.pairs.size(), r.intersecting);
}

TEST(Population, FitsConvergeAndBodiesMeetTheirTargets) {
  for (const char* sex : {"female", "male"}) {
    const Population& p = population(sex);
    const AnsurStats& s = stats(sex);
    ASSERT_EQ(p.bodies.size(), p.options.n) << sex;
    EXPECT_EQ(p.candidates, p.bodies.size() + p.failedFits + p.selfIntersecting);
    EXPECT_GT(p.density.densityKgPerM3, 900) << sex;
    EXPECT_LT(p.density.densityKgPerM3, 1300) << sex;
    for (const PopulationBody& b : p.bodies) {
      EXPECT_LT(b.fit.maxResidualSd, p.options.acceptSd) << sex << " " << b.index;
      for (std::size_t i = 0; i < p.measurementNames.size(); ++i) {
        const std::string& name = p.measurementNames[i];
        if (std::find(p.options.unfitted.begin(), p.options.unfitted.end(), name) !=
            p.options.unfitted.end())
          continue;
        const double sd = s.sd[s.indexOf(name)];
        // achieved and target are rounded to 0.01 mm / 0.001 kg.
        EXPECT_LT(std::abs(b.achieved[i] - b.target[i]), p.options.acceptSd * sd + 0.02)
            << sex << " body " << b.index << " " << name;
      }
    }
  }
}

// Every stored body rebuilds from its slider values with basis.build() and measures what the file
// says; none of the kept ones self-intersects (beyond the contact depth).
TEST(Population, BodiesRebuildAndDoNotSelfIntersect) {
  for (const char* sex : {"female", "male"}) {
    const Population& p = population(sex);
    const int mass = static_cast<int>(
        std::find(p.measurementNames.begin(), p.measurementNames.end(), "body_mass") -
        p.measurementNames.begin());
    const double densityScale =
        p.density.densityKgPerM3 /
        definitions().measurements[measurer().indexOf("body_mass")].densityKgPerM3;
    for (std::size_t i = 0; i < p.bodies.size(); ++i) {
      auto body = bodyBasis().build(bodySliders(p, i));
      ASSERT_TRUE(body.isOk());
      auto values = measurer().measure(body.value());
      ASSERT_TRUE(values.isOk());
      for (std::size_t k = 0; k < p.measurementNames.size(); ++k) {
        double v = values.value()[measurer().indexOf(p.measurementNames[k])];
        if (static_cast<int>(k) == mass) v *= densityScale;
        EXPECT_NEAR(v, p.bodies[i].achieved[k], 0.006) << sex << " " << p.measurementNames[k];
      }
      const SelfIntersectionReport r = checker().check(body.value());
      EXPECT_EQ(r.sameSidePairs, 0u) << sex << " body " << p.bodies[i].index;
      EXPECT_EQ(r.armInside, 0u) << sex << " body " << p.bodies[i].index;
      EXPECT_LE(r.midlineDepthMm, p.options.contactDepthMm) << sex << " body " << p.bodies[i].index;
    }
  }
}

// Same inputs, same bytes, whatever the thread count; and the file is what it says.
TEST(Population, IsDeterministicAndTheFileRoundTrips) {
  const Population& p = population("female");
  auto again = buildPopulation(bodyBasis(), measurer(), stats("female"), reducedOptions(20, 1));
  ASSERT_TRUE(again.isOk()) << again.status().toString();
  const std::string text = toJson(p);
  EXPECT_EQ(text, toJson(again.value()));
  const nlohmann::json doc = nlohmann::json::parse(text);
  EXPECT_EQ(doc["format"], "bodyfit-population");
  EXPECT_EQ(doc["bodies"].size(), p.bodies.size());
  EXPECT_EQ(doc["sliders"].size(), p.sliders.size());
  EXPECT_EQ(doc["bodies"][0]["sliders"].size(), p.sliders.size());
  EXPECT_EQ(doc["bodies"][0]["target"].size(), p.measurementNames.size());
  // Another seed, other bodies.
  PopulationOptions other = reducedOptions(4, 2);
  other.seed = 8;
  auto different = buildPopulation(bodyBasis(), measurer(), stats("female"), other);
  ASSERT_TRUE(different.isOk());
  EXPECT_NE(different.value().bodies[0].target, p.bodies[0].target);
}

// The first n draws are moment-matched: with nothing dropped (no check, every fit accepted), the
// sampled targets have exactly ANSUR's mean and covariance, not merely up to sampling noise.
TEST(Population, DrawsHaveExactlyAnsursMeanAndCovariance) {
  PopulationOptions o = reducedOptions(60, 2);
  o.pilot = 0;
  o.mass = MassMode::kCalibrate;  // no pilot to calibrate the density from
  o.maxIterations = 1;
  o.acceptSd = 1e9;
  o.checkIntersections = false;
  auto built = buildPopulation(bodyBasis(), measurer(), stats("male"), o);
  ASSERT_TRUE(built.isOk()) << built.status().toString();
  const Population& p = built.value();
  ASSERT_EQ(p.candidates, 60u);
  const AnsurStats& s = stats("male");
  const auto n = static_cast<Eigen::Index>(p.bodies.size());
  const auto m = static_cast<Eigen::Index>(p.measurementNames.size());
  Eigen::MatrixXd x(n, m);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < m; ++j) x(i, j) = p.bodies[i].target[j];
  const Eigen::RowVectorXd mean = x.colwise().mean();
  const Eigen::MatrixXd centred = x.rowwise() - mean;
  const Eigen::MatrixXd cov = centred.transpose() * centred / static_cast<double>(n - 1);
  for (Eigen::Index a = 0; a < m; ++a) {
    const int sa = s.indexOf(p.measurementNames[a]);
    EXPECT_NEAR(mean[a], s.mean[sa], 0.005) << p.measurementNames[a];  // targets: 0.01 rounding
    for (Eigen::Index b = 0; b < m; ++b) {
      const int sb = s.indexOf(p.measurementNames[b]);
      EXPECT_NEAR(cov(a, b), s.covariance(sa, sb), 0.01 * s.sd[sa] * s.sd[sb] + 0.01)
          << p.measurementNames[a] << " / " << p.measurementNames[b];
    }
  }
}

TEST(Population, BadOptionsAreInvalidArgument) {
  PopulationOptions o = reducedOptions(0, 1);
  EXPECT_EQ(buildPopulation(bodyBasis(), measurer(), stats("male"), o).status().code(),
            ErrorCode::kInvalidArgument);
  o = reducedOptions(2, 1);
  o.unfitted = {"no_such_measurement"};
  EXPECT_EQ(buildPopulation(bodyBasis(), measurer(), stats("male"), o).status().code(),
            ErrorCode::kInvalidArgument);
  o = reducedOptions(2, 1);
  o.redraws = 4;
  EXPECT_EQ(buildPopulation(bodyBasis(), measurer(), stats("male"), o).status().code(),
            ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace bodyfit::population
