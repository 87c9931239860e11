// The body basis built by the CMake build (bodyfit import-makehuman), loaded once per test process.
#pragma once

#include "bodyfit/body_basis.h"

namespace bodyfit::testing {

// Loads BODYFIT_BASIS_PATH; fails the calling test (ASSERT) when it is missing or invalid.
const BodyBasis& bodyBasis();

// Largest |p_i − mirror(p_{m(i)})| over all vertices, mm: 0 for an exactly mirror-symmetric body.
double mirrorAsymmetry(const Mesh& body, const std::vector<uint32_t>& mirror);

// Slider values drawn uniformly from every slider's range with a fixed seed (adult ages only).
SliderValues randomSliders(const BodyBasis& basis, unsigned seed, double spread = 1.0);

}  // namespace bodyfit::testing
