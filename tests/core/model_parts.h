// A model's Parts rebuilt from its public accessors (its rig aside), with the model's own basis
// storage: what a test changes one part of before ShapeModel::fromParts.
#pragma once

#include "bodyfit/model.h"

namespace bodyfit::testing {

inline ShapeModel::Parts partsOf(const ShapeModel& m) {
  ShapeModel::Parts p;
  p.vertexCount = static_cast<uint32_t>(m.vertexCount());
  p.faces = m.faces();
  p.definitions = m.definitions();
  p.mean = m.mean();
  p.basis = m.basis();
  p.basisStorage = m.basisStorage();
  p.variances = m.variances();
  p.explainedVariance = m.explainedVariance();
  p.jointMean = m.jointMean();
  p.jointCovariance = m.jointCovariance();
  p.regression = m.regression();
  p.ridgeLambda = m.ridgeLambda();
  p.densityKgPerM3 = m.densityKgPerM3();
  p.trainingBodies = static_cast<uint32_t>(m.trainingBodies());
  p.testIndices = m.testIndices();
  p.testIds = m.testIds();
  p.provenanceJson = m.provenanceJson();
  return p;
}

}  // namespace bodyfit::testing
