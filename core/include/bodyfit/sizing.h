// Size recommendation: from any subset of a shopper's measurements, which size of a garment fits,
// how sure that is, and how each zone of the garment fits (docs/size-recommendation.md).
//
// Three pieces, each loaded from text and checked before use:
//   SizingModel  the population's Gaussian over the catalogue measurements (names, definitions,
//                plausible ranges, means, covariance, the noise of a shopper's own measuring):
//                `bodyfit-sizing/1`, a few KB, so a recommendation needs no mesh model.
//   SizeChart    a garment's sizes as body intervals per dimension (ISO 8559-2):
//                `bodyfit-sizechart/1` (docs/size-charts.md).
//   recommendSize  the posterior over the measurements given what was entered, each size's
//                probability of being the best fit (by posterior draws, so correlated girths move
//                together), per-zone verdicts, "between two sizes", "no size fits", ask-next.
//
// Everything is in millimetres (body_mass in kilograms). Results are deterministic: the draws
// come from a fixed-seed generator of the module's own, identical natively and in wasm.
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bodyfit/status.h"

namespace bodyfit {

// One catalogue measurement as a sizing model knows it.
struct SizingMeasurement {
  std::string name;         // API name, e.g. "chest_circumference"
  std::string unit;         // "mm" or "kg"
  std::string description;  // where the tape goes, in words
  double min = 0, max = 0;  // plausible range: entered values outside are MeasurementOutOfRange
  double entrySd = 0;       // SD of a shopper's own measurement of it (self-measurement noise)
  bool askable = false;     // a shopper can take it alone with a tape (ask-next candidates)
};

class SizingModel {
 public:
  // From `bodyfit-sizing/1` JSON. SizingModel errors name the field: wrong format, a missing or
  // mistyped field, sizes that disagree, non-finite numbers, a covariance that is not symmetric
  // positive definite, a range with min ≥ max.
  static Result<SizingModel> fromJson(const std::string& text);
  // From parts (the CLI builds one from a shape model); the same checks as fromJson.
  static Result<SizingModel> fromParts(std::string sex, std::vector<SizingMeasurement> measurements,
                                       Eigen::VectorXd mean, Eigen::MatrixXd covariance,
                                       std::string provenanceJson);
  // Deterministic pretty-printed JSON that fromJson reads back to an equal model.
  std::string toJson() const;

  const std::string& sex() const { return sex_; }
  const std::vector<SizingMeasurement>& measurements() const { return measurements_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::MatrixXd& covariance() const { return covariance_; }
  const std::string& provenanceJson() const { return provenanceJson_; }
  // Index of a measurement by name, or −1.
  int index(const std::string& name) const;

 private:
  SizingModel() = default;
  std::string sex_;
  std::vector<SizingMeasurement> measurements_;
  Eigen::VectorXd mean_;
  Eigen::MatrixXd covariance_;
  std::string provenanceJson_ = "{}";
};

class ShapeModel;

// The sizing model of a mesh model: the measurement block of its joint Gaussian, its definitions
// and plausible ranges, the default entry noise (docs/size-recommendation.md: stature and body mass
// from ANSUR II's self-reports against the measured values, girths and lengths assumed) and the
// measurements a shopper can take alone. `sex` "" reads it from the model's provenance.
Result<SizingModel> sizingModelFromShapeModel(const ShapeModel& model, const std::string& sex = "");

enum class DimensionRole { kPrimary, kSecondary };

struct ChartDimension {
  std::string measurement;  // a catalogue name of the sizing model
  DimensionRole role = DimensionRole::kSecondary;
  double weight = 1;           // its share of a size's fit cost
  std::string definitionNote;  // where the chart's measurement differs from bodyfit's, or ""
};

// A body interval in mm; an open end is nullopt (ISO 8559-2 allows "and above").
struct BodyInterval {
  std::optional<double> lo, hi;
};

struct ChartSize {
  std::string label;
  // Per chart dimension (same order as SizeChart::dimensions); a secondary dimension a size does
  // not constrain has neither end.
  std::vector<BodyInterval> body;
  std::vector<std::optional<double>> garment;  // finished garment measurement (mm), per dimension
  double stretch = 0;  // fraction the fabric stretches: widens the upper ends by that share
};

struct SizeChart {
  std::string name;
  std::string garment;     // top, shirt, blouse, dress, jacket, coat, trousers, jeans, skirt, …
  std::string sex;         // female, male or unisex
  std::string sizeSystem;  // schema.org sizeSystem, e.g. "EU", "US", "ISO 8559-2"
  std::string sizeGroup;   // Merchant size_type: regular, petite, plus, tall, big, maternity
  std::string sourceUnit;  // the unit the chart was written in ("mm", "cm" or "in")
  std::vector<ChartDimension> dimensions;
  std::vector<ChartSize> sizes;  // smallest first
  int primary = 0;               // index into dimensions
};

// Parses and checks a `bodyfit-sizechart/1` chart against the model's catalogue. SizeChart errors
// name the exact field, e.g. "sizes[2].body.chest_circumference: interval [92, 88] is reversed".
Result<SizeChart> parseSizeChart(const std::string& text, const SizingModel& model);

enum class FitPreference { kTight, kRegular, kLoose };
const char* fitPreferenceName(FitPreference fit);
Result<FitPreference> parseFitPreference(const std::string& name);

struct SizeRequest {
  std::map<std::string, double> entered;  // name → value, mm (body_mass kg)
  FitPreference fit = FitPreference::kRegular;
  std::vector<std::string> inStock;  // labels that may be recommended; empty = every size
  // Override of the model's entry noise for every entered value (mm, kg for body_mass); < 0 keeps
  // each measurement's own. 0 treats entries as exact.
  double entrySdOverride = -1;
  bool askNext = true;  // rank the unentered measurements by how much they would help
};

// Five levels, snug to roomy, of how a zone of a size fits the predicted body.
enum class FitLevel { kTight, kSlightlyTight, kGood, kSlightlyLoose, kLoose };
const char* fitLevelName(FitLevel level);

struct ZoneFit {
  std::string measurement;
  bool entered = false;
  double predicted = 0, sd = 0;  // posterior mean and SD of the body measurement (mm)
  BodyInterval interval;         // the size's interval after fit preference and stretch
  double insideProbability = 0;  // P(body measurement inside the interval)
  FitLevel level = FitLevel::kGood;
  std::optional<double> ease;  // garment − predicted body, when the chart gives the garment
};

struct SizeFit {
  std::string label;
  double probability = 0;  // share of posterior draws for which it is the best in-stock size
  bool inStock = true;
  std::vector<ZoneFit> zones;  // per chart dimension
};

struct AskNext {
  std::string measurement;
  double expectedTopProbability = 0;  // expected P(top size) once its answer is known
};

struct Recommendation {
  std::vector<SizeFit> sizes;  // chart order
  int best = -1;               // index into sizes: highest probability (in stock)
  int runnerUp = -1;           // second highest, or −1
  // The top two are close (runner-up ≥ half the best's probability): "between M and L", and the
  // zone that most favours the runner-up decides.
  bool between = false;
  std::string decidingZone;
  // The predicted primary measurement lies beyond the chart's range: which end, by how much.
  struct NoFit {
    bool noSizeFits = false;
    std::string end;  // "above_largest" or "below_smallest"
    std::string zone;
    double byMm = 0;
  } noFit;
  std::vector<AskNext> askNext;  // best first, at most 3; empty when askNext was off
  // Posterior over every catalogue measurement (model order).
  std::vector<std::string> names;
  Eigen::VectorXd posteriorMean, posteriorSd;
};

// InvalidArgument for an unknown measurement, fit preference or in-stock label, or a chart for
// another sex; MeasurementOutOfRange naming the measurement and its range for a value outside it
// (or not finite).
Result<Recommendation> recommendSize(const SizingModel& model, const SizeChart& chart,
                                     const SizeRequest& request);

// The recommendation as JSON, the one shape the CLI prints and the JS API returns (camelCase keys;
// intervals as {lo, hi} in mm with null for an open end; `noSizeFits` null when a size fits;
// `posterior` {name: {mean, sd}}). Numbers are rounded to 0.01 mm and probabilities to 1e-4.
std::string recommendationToJson(const Recommendation& recommendation);
// A chart as the engine read it (mm): name, garment, sex, sizeSystem, sizeGroup, unit, primary,
// dimensions [{measurement, role, weight, definitionNote}], sizes [{label, body {name: {lo, hi}},
// garment {name: mm}, stretch}].
std::string sizeChartToJson(const SizeChart& chart);

}  // namespace bodyfit
