// What a user interface shows about a model and a body, beyond the estimate itself: each
// measurement's definition, unit, ISO 20685-1 allowance, population statistics and plausible
// range; the model's sex; the geometry each measurement used on a body ("explain"); and vertex
// normals for drawing. Read-only views of a ShapeModel; nothing here changes an estimate.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "bodyfit/measure.h"
#include "bodyfit/mesh.h"
#include "bodyfit/model.h"
#include "bodyfit/status.h"

namespace bodyfit {

struct MeasurementInfo {
  std::string name;
  MeasurementKind kind = MeasurementKind::kHeight;
  std::string description;
  std::string unit;           // "kg" for volumes (body mass), "mm" otherwise
  double allowance = 0;       // ISO 20685-1, in `unit`
  double populationMean = 0;  // the training population's mean (the model's joint mean)
  double populationSd = 0;    // and standard deviation (√ of the joint covariance diagonal)
  double min = 0, max = 0;    // ShapeModel::plausibleRange (model.h)
};

// One entry per measurement, in the model's order.
std::vector<MeasurementInfo> describeMeasurements(const ShapeModel& model);

// The "sex" field of the model's provenance ("female", "male"), or "" when it has none.
std::string modelSex(const ShapeModel& model);

// Area-weighted unit vertex normals, xyz per vertex. A vertex whose faces have no area gets
// (0, 1, 0), so the result is always finite. Precondition: indices in range.
std::vector<float> vertexNormals(const Mesh& mesh);

// The geometry of every measurement on a body of the model's topology (Measurer's explain).
// Create once per model (it builds the template's connectivity), then explain many bodies.
class Explainer {
 public:
  static Result<Explainer> create(const ShapeModel& model);
  // The same from the model's measurer (Estimator::measurer), sharing its connectivity instead
  // of building it again.
  static Explainer create(const Measurer& measurer);
  // Values and explain geometry, in the model's measurement order; errors as
  // Measurer::measureDetailed (InvalidArgument for another topology, NoIntersection).
  Result<std::vector<MeasurementResult>> explain(const Mesh& body) const;

 private:
  explicit Explainer(std::shared_ptr<const Measurer> measurer) : measurer_(std::move(measurer)) {}
  std::shared_ptr<const Measurer> measurer_;
};

}  // namespace bodyfit
