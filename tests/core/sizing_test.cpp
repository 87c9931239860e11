// The size recommendation: the sizing-model file, the size-chart loader (its errors name the exact
// field; fuzzed), and the engine against closed forms (Gaussian interval masses, the conditional
// Gaussian) and against the behaviour a shopper expects (fit preference, no size fits, ask next).
#include "bodyfit/sizing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>

#include "bodyfit/model.h"

namespace bodyfit {
namespace {

struct Var {
  const char* name;
  double mean, sd;
  bool askable;
};

// A Gaussian sizing model over `vars` with correlation matrix `corr` (row-major, n × n).
SizingModel makeModel(const std::vector<Var>& vars, const std::vector<double>& corr,
                      const std::string& sex = "female") {
  const auto n = static_cast<Eigen::Index>(vars.size());
  std::vector<SizingMeasurement> list;
  Eigen::VectorXd mean(n);
  Eigen::MatrixXd cov(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Var& v = vars[static_cast<std::size_t>(i)];
    SizingMeasurement m;
    m.name = v.name;
    m.unit = std::string(v.name) == "body_mass" ? "kg" : "mm";
    m.description = "test";
    m.min = v.mean - 8 * v.sd;
    m.max = v.mean + 8 * v.sd;
    m.entrySd = 0;
    m.askable = v.askable;
    list.push_back(m);
    mean[i] = v.mean;
    for (Eigen::Index j = 0; j < n; ++j)
      cov(i, j) =
          corr[static_cast<std::size_t>(i * n + j)] * v.sd * vars[static_cast<std::size_t>(j)].sd;
  }
  Result<SizingModel> model = SizingModel::fromParts(sex, list, mean, cov, "{}");
  EXPECT_TRUE(model.isOk()) << model.status().toString();
  return std::move(model).value();
}

SizingModel chestModel() { return makeModel({{"chest_circumference", 900, 40, true}}, {1}); }

// Sizes of 40 mm from 820 to 980, open at both ends.
constexpr const char* kChestChart = R"({
  "format": "bodyfit-sizechart/1", "name": "test tops", "garment": "top", "sex": "female",
  "unit": "mm",
  "dimensions": [{"measurement": "chest_circumference", "role": "primary"}],
  "sizes": [
    {"label": "S", "body": {"chest_circumference": [null, 860]}},
    {"label": "M", "body": {"chest_circumference": [860, 900]}},
    {"label": "L", "body": {"chest_circumference": [900, 940]}},
    {"label": "XL", "body": {"chest_circumference": [940, 980]}}
  ]})";

SizeChart parse(const std::string& text, const SizingModel& model) {
  Result<SizeChart> chart = parseSizeChart(text, model);
  EXPECT_TRUE(chart.isOk()) << chart.status().toString();
  return std::move(chart).value();
}

Recommendation recommend(const SizingModel& model, const SizeChart& chart, SizeRequest request) {
  Result<Recommendation> r = recommendSize(model, chart, request);
  EXPECT_TRUE(r.isOk()) << r.status().toString();
  return std::move(r).value();
}

double normalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

TEST(SizingModel, JsonRoundTripsAndChecksItsFields) {
  const SizingModel model = makeModel(
      {{"stature", 1650, 65, false}, {"chest_circumference", 900, 40, true}}, {1, 0.4, 0.4, 1});
  Result<SizingModel> back = SizingModel::fromJson(model.toJson());
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  EXPECT_EQ(back.value().toJson(), model.toJson());
  EXPECT_EQ(back.value().sex(), "female");
  EXPECT_EQ(back.value().index("chest_circumference"), 1);

  const std::string good = model.toJson();
  auto expectError = [&](std::string text, const std::string& message) {
    Result<SizingModel> r = SizingModel::fromJson(text);
    ASSERT_FALSE(r.isOk()) << message;
    EXPECT_EQ(r.status().code(), ErrorCode::kModelFormat);
    EXPECT_NE(r.status().message().find(message), std::string::npos) << r.status().message();
  };
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  expectError("{", "not valid JSON");
  expectError(replaced("bodyfit-sizing/1", "bodyfit-sizing/9"), "format: 'bodyfit-sizing/9'");
  expectError(replaced("\"female\"", "\"robot\""), "sex: must be female or male");
  expectError(replaced("\"min\": 1130", "\"min\": 9130"), "measurements[0]: plausible range");
  expectError(replaced("\"entry_sd\": 0", "\"entry_sd\": -1"), "measurements[0].entry_sd");
  expectError(replaced("\"askable\": false", "\"askable\": 3"), "measurements[0].askable");
  expectError(replaced("\"covariance\"", "\"covariances\""), "covariances: unknown field");
  expectError(replaced("4225.0", "-4225.0"), "covariance: is not positive definite");
  expectError(replaced("1650.0", "\"tall\""), "mean[0]: must be a finite number");
}

TEST(SizeChart, ReadsUnitsOpenEndsAndGarmentMeasurements) {
  const SizingModel model = chestModel();
  const SizeChart chart = parse(R"({
    "format": "bodyfit-sizechart/1", "garment": "top", "sex": "unisex", "unit": "in",
    "size_system": "US", "size_group": "tall", "stretch": 0.05,
    "dimensions": [{"measurement": "chest_circumference", "role": "primary", "weight": 2,
                    "definition_note": "taken over a bra"}],
    "sizes": [{"label": "S", "body": {"chest_circumference": [null, 34]},
               "garment": {"chest_circumference": 38}},
              {"label": "M", "body": {"chest_circumference": [34, null]}, "stretch": 0}]})",
                                model);
  EXPECT_EQ(chart.sizeSystem, "US");
  EXPECT_EQ(chart.sizeGroup, "tall");
  EXPECT_EQ(chart.dimensions[0].weight, 2);
  EXPECT_EQ(chart.dimensions[0].definitionNote, "taken over a bra");
  EXPECT_FALSE(chart.sizes[0].body[0].lo.has_value());
  EXPECT_NEAR(*chart.sizes[0].body[0].hi, 34 * 25.4, 1e-9);
  EXPECT_NEAR(*chart.sizes[0].garment[0], 38 * 25.4, 1e-9);
  EXPECT_EQ(chart.sizes[0].stretch, 0.05);
  EXPECT_EQ(chart.sizes[1].stretch, 0);
  EXPECT_FALSE(chart.sizes[1].body[0].hi.has_value());
}

struct BadChart {
  const char* from;
  const char* to;
  const char* message;
};

TEST(SizeChart, RejectsBadChartsNamingTheField) {
  const SizingModel model =
      makeModel({{"chest_circumference", 900, 40, true}, {"hip_circumference", 980, 45, true}},
                {1, 0.7, 0.7, 1});
  const std::string good = R"({
    "format": "bodyfit-sizechart/1", "garment": "top", "sex": "female", "unit": "cm",
    "dimensions": [{"measurement": "chest_circumference", "role": "primary"},
                   {"measurement": "hip_circumference", "role": "secondary"}],
    "sizes": [
      {"label": "S", "body": {"chest_circumference": [82, 86], "hip_circumference": [90, 94]}},
      {"label": "M", "body": {"chest_circumference": [86, 90], "hip_circumference": [94, 98]}},
      {"label": "L", "body": {"chest_circumference": [90, 94], "hip_circumference": [98, 102]}}
    ]})";
  ASSERT_TRUE(parseSizeChart(good, model).isOk());
  const BadChart cases[] = {
      {"[90, 94], \"hip", "[94, 90], \"hip",
       "sizes[2].body.chest_circumference: interval [94, 90] is reversed"},
      {"\"chest_circumference\", \"role\": \"primary\"", "\"bust\", \"role\": \"primary\"",
       "dimensions[0].measurement: unknown measurement 'bust' (known: chest_circumference, "
       "hip_circumference)"},
      {"[86, 90], \"hip", "[85, 90], \"hip",
       "sizes[1].body.chest_circumference: interval [85, 90] overlaps sizes[0]'s [82, 86]"},
      {"[98, 102]", "[93, 102]",
       "sizes[2].body.hip_circumference: interval [93, 102] does not grow from sizes[1]'s [94, "
       "98] (sizes must grow)"},
      {"[90, 94], \"hip", "[78, 82], \"hip",
       "sizes[2].body.chest_circumference: interval [78, 82]"},
      {"\"role\": \"primary\"", "\"role\": \"secondary\"", "dimensions: no primary dimension"},
      {"\"role\": \"secondary\"", "\"role\": \"primary\"", "dimensions[1].role: a second primary"},
      {"\"unit\": \"cm\"", "\"unit\": \"furlong\"", "unit: 'furlong' is not one of mm, cm, in"},
      {"\"label\": \"M\"", "\"label\": \"S\"", "sizes[1].label: 'S' repeats sizes[0]"},
      {"\"label\": \"M\"", "\"label\": \"\"", "sizes[1].label: must be 1 to 40 characters"},
      {"\"sex\": \"female\"", "\"sex\": \"cat\"", "sex: 'cat' is not one of female, male, unisex"},
      {"\"garment\": \"top\"", "\"garmnet\": \"top\"", "garmnet: unknown field"},
      {"\"format\": \"bodyfit-sizechart/1\"", "\"format\": \"sizechart\"", "format: 'sizechart'"},
      {"[82, 86], \"hip", "[null, null], \"hip",
       "sizes[0].body.chest_circumference: both ends are open"},
      {"[86, 90], \"hip", "[86, null], \"hip",
       "sizes[1].body.chest_circumference: only the last size may be open above"},
      {"[86, 90], \"hip", "[null, 90], \"hip",
       "sizes[1].body.chest_circumference: only the first size may be open below"},
      {"\"hip_circumference\": [94, 98]", "\"neck_circumference\": [94, 98]",
       "sizes[1].body.neck_circumference: not one of the chart's dimensions"},
      {"\"chest_circumference\": [86, 90], ", "",
       "sizes[1].body.chest_circumference: missing (the primary dimension)"},
      {"[86, 90], \"hip", "[86, \"90\"], \"hip",
       "sizes[1].body.chest_circumference: ends must be finite numbers or null"},
      {"[86, 90], \"hip", "[86], \"hip", "sizes[1].body.chest_circumference: must be [low, high]"},
      {"\"role\": \"secondary\"", "\"role\": \"secondary\", \"weight\": 0",
       "dimensions[1].weight: 0 is not in (0, 100]"},
      {"\"unit\": \"cm\"", "\"unit\": \"cm\", \"stretch\": 2", "stretch: 2 is not in [0, 1]"},
      {"[82, 86], \"hip", "[82, 1e308], \"hip",
       "sizes[0].body.chest_circumference: 1e+308 is not a plausible body length"},
  };
  for (const BadChart& c : cases) {
    std::string text = good;
    const std::size_t at = text.rfind(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    text.replace(at, std::string(c.from).size(), c.to);
    Result<SizeChart> r = parseSizeChart(text, model);
    ASSERT_FALSE(r.isOk()) << "accepted: " << c.message;
    EXPECT_EQ(r.status().code(), ErrorCode::kSizeChart);
    EXPECT_NE(r.status().message().find(c.message), std::string::npos)
        << "got: " << r.status().message() << "\nwant: " << c.message;
  }
  const auto empty =
      parseSizeChart(good.substr(0, good.find("\"sizes\"")) + "\"sizes\": []}", model);
  ASSERT_FALSE(empty.isOk());
  EXPECT_EQ(empty.status().message(), "sizes: is empty");
  EXPECT_EQ(parseSizeChart("not json", model).status().message(), "(top level): not valid JSON");
  EXPECT_EQ(parseSizeChart("[1]", model).status().code(), ErrorCode::kSizeChart);
}

// Random edits of a valid chart: every result is a parsed chart the engine can use or a typed
// error naming a field; nothing crashes (the sanitizer build runs this too).
TEST(SizeChart, FuzzedChartsParseOrFailCleanly) {
  const SizingModel model =
      makeModel({{"chest_circumference", 900, 40, true}, {"hip_circumference", 980, 45, true}},
                {1, 0.7, 0.7, 1});
  const std::string seed =
      R"({"format":"bodyfit-sizechart/1","garment":"top","sex":"female",)"
      R"("unit":"cm","stretch":0.02,"dimensions":[{"measurement":)"
      R"("chest_circumference","role":"primary","weight":3},{"measurement":)"
      R"("hip_circumference","role":"secondary"}],"sizes":[{"label":"S",)"
      R"("body":{"chest_circumference":[null,86],"hip_circumference":[90,94]}},)"
      R"({"label":"M","body":{"chest_circumference":[86,90]},"garment":)"
      R"({"chest_circumference":96}},{"label":"L","body":)"
      R"({"chest_circumference":[90,null],"hip_circumference":[98,102]}}]})";
  ASSERT_TRUE(parseSizeChart(seed, model).isOk());
  const char* tokens[] = {"null",
                          "-1",
                          "0",
                          "1e308",
                          "\"\"",
                          "[",
                          "]",
                          "{",
                          "}",
                          ",",
                          ":",
                          "\"x\"",
                          "[1,2]",
                          "NaN",
                          "true",
                          "94",
                          "\"chest_circumference\""};
  uint64_t state = 42;
  auto next = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return state >> 33;
  };
  int parsed = 0, rejected = 0;
  for (int i = 0; i < 4000; ++i) {
    std::string text = seed;
    for (int edits = 1 + static_cast<int>(next() % 3); edits > 0; --edits) {
      const std::size_t at = next() % text.size();
      switch (next() % 4) {
        case 0:
          text.erase(at, 1 + next() % 6);
          break;
        case 1:
          text.insert(at, tokens[next() % std::size(tokens)]);
          break;
        case 2:
          text[at] = static_cast<char>(next() % 128);
          break;
        default:
          if (std::isdigit(static_cast<unsigned char>(text[at]))) text[at] = '0' + next() % 10;
      }
    }
    Result<SizeChart> r = parseSizeChart(text, model);
    if (!r.isOk()) {
      ++rejected;
      EXPECT_EQ(r.status().code(), ErrorCode::kSizeChart);
      EXPECT_NE(r.status().message().find(": "), std::string::npos) << r.status().message();
      continue;
    }
    ++parsed;
    SizeRequest request;
    request.entered = {{"chest_circumference", 880}};
    Result<Recommendation> rec = recommendSize(model, r.value(), request);
    if (!rec.isOk()) continue;  // e.g. the edit turned the chart male
    double sum = 0;
    for (const SizeFit& s : rec.value().sizes) {
      sum += s.probability;
      for (const ZoneFit& z : s.zones) EXPECT_TRUE(std::isfinite(z.predicted));
    }
    EXPECT_NEAR(sum, 1, 1e-9);
  }
  EXPECT_GT(parsed, 50);
  EXPECT_GT(rejected, 1000);
}

TEST(Recommend, OneDimensionGivesTheGaussianMassOfEachInterval) {
  const SizingModel model = chestModel();
  const SizeChart chart = parse(kChestChart, model);
  const Recommendation r = recommend(model, chart, {});
  // Nothing entered: the body is N(900, 40²); each size is best exactly on its interval (XL also
  // beyond 980, where it is the least tight).
  const double cuts[] = {-1e9, 860, 900, 940, 1e9};
  for (std::size_t s = 0; s < 4; ++s) {
    const double mass = normalCdf((cuts[s + 1] - 900) / 40) - normalCdf((cuts[s] - 900) / 40);
    EXPECT_NEAR(r.sizes[s].probability, mass, 0.035) << r.sizes[s].label;
  }
  EXPECT_NEAR(r.sizes[1].zones[0].insideProbability, normalCdf(0) - normalCdf(-1), 0.035);
  EXPECT_TRUE(r.between);  // M and L are both 0.34
}

TEST(Recommend, PosteriorIsTheConditionalGaussianWithEntryNoise) {
  const double rho = 0.6, sdS = 65, sdC = 40, noise = 17;
  SizingModel base = makeModel(
      {{"stature", 1650, sdS, false}, {"chest_circumference", 900, sdC, true}}, {1, rho, rho, 1});
  std::vector<SizingMeasurement> list = base.measurements();
  list[0].entrySd = noise;
  const SizingModel model =
      SizingModel::fromParts("female", list, base.mean(), base.covariance(), "{}").value();
  const SizeChart chart = parse(kChestChart, model);
  SizeRequest request;
  request.entered = {{"stature", 1750}};
  const Recommendation r = recommend(model, chart, request);
  const double gain = rho * sdS * sdC / (sdS * sdS + noise * noise);
  EXPECT_NEAR(r.posteriorMean[1], 900 + gain * 100, 1e-6);
  EXPECT_NEAR(r.posteriorSd[1], std::sqrt(sdC * sdC - gain * rho * sdS * sdC), 1e-6);
  const double sStature = sdS * noise / std::sqrt(sdS * sdS + noise * noise);
  EXPECT_NEAR(r.posteriorSd[0], sStature, 1e-6);  // the entry itself is uncertain too
  EXPECT_NEAR(r.sizes[1].zones[0].predicted, r.posteriorMean[1], 1e-9);
}

SizeRequest chestAt(double mm, FitPreference fit = FitPreference::kRegular) {
  SizeRequest request;
  request.entered = {{"chest_circumference", mm}};
  request.fit = fit;
  return request;
}

TEST(Recommend, FitPreferenceMovesTheSizeNearABoundary) {
  const SizingModel model = chestModel();
  const SizeChart chart = parse(kChestChart, model);
  const Recommendation regular = recommend(model, chart, chestAt(864));
  EXPECT_EQ(regular.sizes[regular.best].label, "M");
  EXPECT_GT(regular.sizes[regular.best].probability, 0.99);
  EXPECT_EQ(fitLevelName(regular.sizes[1].zones[0].level), std::string("slightly_loose"));
  const Recommendation tight = recommend(model, chart, chestAt(864, FitPreference::kTight));
  EXPECT_EQ(tight.sizes[tight.best].label, "S");
  const Recommendation loose = recommend(model, chart, chestAt(895, FitPreference::kLoose));
  EXPECT_EQ(loose.sizes[loose.best].label, "L");
  EXPECT_EQ(recommend(model, chart, chestAt(895)).sizes[1].label, "M");
}

TEST(Recommend, VerdictsBetweenAndNoSizeFits) {
  const SizingModel model = chestModel();
  const SizeChart chart = parse(kChestChart, model);
  const Recommendation middle = recommend(model, chart, chestAt(875));
  EXPECT_EQ(fitLevelName(middle.sizes[1].zones[0].level), std::string("good"));
  EXPECT_EQ(fitLevelName(middle.sizes[0].zones[0].level), std::string("slightly_tight"));
  EXPECT_EQ(fitLevelName(middle.sizes[3].zones[0].level), std::string("loose"));
  EXPECT_FALSE(middle.between);
  EXPECT_FALSE(middle.noFit.noSizeFits);

  // Exactly on the M/L boundary, with the default entry noise of a self-measured girth.
  SizeRequest edge = chestAt(900);
  edge.entrySdOverride = 15;
  const Recommendation between = recommend(model, chart, edge);
  EXPECT_TRUE(between.between);
  EXPECT_NEAR(between.sizes[1].probability, 0.5, 0.06);
  EXPECT_EQ(between.decidingZone, "chest_circumference");

  const Recommendation big = recommend(model, chart, chestAt(1060));
  EXPECT_EQ(big.sizes[big.best].label, "XL");
  EXPECT_EQ(fitLevelName(big.sizes[3].zones[0].level), std::string("tight"));
  ASSERT_TRUE(big.noFit.noSizeFits);
  EXPECT_EQ(big.noFit.end, "above_largest");
  EXPECT_EQ(big.noFit.zone, "chest_circumference");
  EXPECT_NEAR(big.noFit.byMm, 80, 1e-6);
  // S is open below: a small body still fits it.
  EXPECT_FALSE(recommend(model, chart, chestAt(700)).noFit.noSizeFits);
}

TEST(Recommend, InStockSizesOnlyAndStretch) {
  const SizingModel model = chestModel();
  const SizeChart chart = parse(kChestChart, model);
  SizeRequest request = chestAt(880);
  request.inStock = {"S", "L"};
  const Recommendation r = recommend(model, chart, request);
  EXPECT_FALSE(r.sizes[1].inStock);
  EXPECT_EQ(r.sizes[1].probability, 0);
  EXPECT_EQ(r.sizes[r.best].label, "L");  // a size up rather than a size down
  std::string stretchy = kChestChart;
  stretchy.replace(stretchy.find("\"unit\": \"mm\""), 12, "\"unit\": \"mm\", \"stretch\": 0.1");
  const Recommendation s = recommend(model, parse(stretchy, model), chestAt(905));
  // 900 · 1.1 = 990 takes 905 in, and so does S's 946; M is the nearer its middle.
  EXPECT_EQ(s.sizes[s.best].label, "M");
  EXPECT_NEAR(*s.sizes[1].zones[0].interval.hi, 990, 1e-9);
}

TEST(Recommend, AsksForTheMeasurementThatDecides) {
  // waist tracks the chest closely, thigh barely: knowing the waist pins the chest down.
  const SizingModel model = makeModel({{"stature", 1650, 65, false},
                                       {"chest_circumference", 900, 40, true},
                                       {"waist_circumference", 780, 45, true},
                                       {"thigh_circumference", 560, 40, true}},
                                      {1, 0.3, 0.2, 0.1,  //
                                       0.3, 1, 0.9, 0.1,  //
                                       0.2, 0.9, 1, 0.1,  //
                                       0.1, 0.1, 0.1, 1});
  const SizeChart chart = parse(kChestChart, model);
  SizeRequest request;
  request.entered = {{"stature", 1650}};
  const Recommendation r = recommend(model, chart, request);
  ASSERT_GE(r.askNext.size(), 2u);
  EXPECT_EQ(r.askNext[0].measurement, "chest_circumference");
  EXPECT_EQ(r.askNext[1].measurement, "waist_circumference");
  EXPECT_GT(r.askNext[1].expectedTopProbability, r.sizes[r.best].probability + 0.1);
  request.entered["chest_circumference"] = 880;
  for (const AskNext& a : recommend(model, chart, request).askNext)
    EXPECT_NE(a.measurement, "chest_circumference");
  request.askNext = false;
  EXPECT_TRUE(recommend(model, chart, request).askNext.empty());
}

TEST(Recommend, IsDeterministicAndRejectsBadRequests) {
  const SizingModel model = chestModel();
  const SizeChart chart = parse(kChestChart, model);
  EXPECT_EQ(recommendationToJson(recommend(model, chart, chestAt(887))),
            recommendationToJson(recommend(model, chart, chestAt(887))));
  auto error = [&](SizeRequest request) {
    Result<Recommendation> r = recommendSize(model, chart, request);
    EXPECT_FALSE(r.isOk());
    return r.isOk() ? Status() : r.status();
  };
  SizeRequest unknown;
  unknown.entered = {{"wingspan", 1800}};
  EXPECT_EQ(error(unknown).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(error(unknown).message(), "unknown measurement 'wingspan'");
  const Status far = error(chestAt(5000));
  EXPECT_EQ(far.code(), ErrorCode::kMeasurementOutOfRange);
  EXPECT_EQ(far.message(),
            "chest_circumference: 5000 mm is outside its plausible range [580, 1220] mm");
  EXPECT_EQ(error(chestAt(std::nan(""))).code(), ErrorCode::kMeasurementOutOfRange);
  SizeRequest stock = chestAt(880);
  stock.inStock = {"XXL"};
  EXPECT_EQ(error(stock).message(), "in-stock size 'XXL' is not in the chart");
  const SizingModel male = makeModel({{"chest_circumference", 1000, 60, true}}, {1}, "male");
  EXPECT_EQ(recommendSize(male, parse(kChestChart, male), {}).status().code(),
            ErrorCode::kInvalidArgument);
  // A chart parsed against a richer catalogue, used with a model that lacks one of its zones.
  const SizingModel both =
      makeModel({{"chest_circumference", 900, 40, true}, {"hip_circumference", 980, 45, true}},
                {1, 0.7, 0.7, 1});
  std::string withHip = kChestChart;
  const std::string primary = "\"role\": \"primary\"}]";
  withHip.replace(withHip.find(primary), primary.size(),
                  "\"role\": \"primary\"}, {\"measurement\": \"hip_circumference\", "
                  "\"role\": \"secondary\"}]");
  const SizeChart hipChart = parse(withHip, both);
  EXPECT_EQ(recommendSize(model, hipChart, chestAt(880)).status().message(),
            "the chart's dimension 'hip_circumference' is not a measurement of the sizing model");
  EXPECT_EQ(parseFitPreference("snug").status().message(),
            "fit preference 'snug' is not one of tight, regular, loose");
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Recommend, FromTheShippedModel) {
  const std::string bytes = readFile(std::string(BODYFIT_DATA_DIR) + "/models/female.bfmodel");
  Result<ShapeModel> mesh =
      ShapeModel::fromBytes(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  ASSERT_TRUE(mesh.isOk()) << mesh.status().toString();
  Result<SizingModel> model = sizingModelFromShapeModel(mesh.value());
  ASSERT_TRUE(model.isOk()) << model.status().toString();
  EXPECT_EQ(model.value().sex(), "female");
  EXPECT_EQ(model.value().measurements().size(), 24u);
  EXPECT_LT(model.value().toJson().size(), 16000u);
  // The committed sizing file is what the tool writes from the shipped model.
  EXPECT_EQ(readFile(std::string(BODYFIT_DATA_DIR) + "/sizing/female.json"),
            model.value().toJson());
  // With the population mean entered, the mean chest's size wins.
  const SizeChart chart = parse(kChestChart, model.value());
  SizeRequest request;
  const int chest = model.value().index("chest_circumference");
  request.entered = {{"chest_circumference", model.value().mean()[chest]}};
  const Recommendation r = recommend(model.value(), chart, request);
  EXPECT_GE(r.sizes[r.best].probability, 0.5);
  for (std::size_t i = 0; i < r.names.size(); ++i) EXPECT_TRUE(std::isfinite(r.posteriorMean[i]));
}

}  // namespace
}  // namespace bodyfit
