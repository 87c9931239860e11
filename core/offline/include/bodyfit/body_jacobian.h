// Derivatives of the body basis: ∂(target weight)/∂(slider), ∂(vertex)/∂(slider), and the
// measurement Jacobian ∂(measurement)/∂(slider) that slider fitting (the training population,
// tools/population) needs.
//
// A target's weight is a product of factors (body_basis.h), w_t = Π_f φ_f(s), and each factor is
// a piecewise-linear function of one slider (or, for ethnicity, a ratio of three), so
//   ∂w_t/∂s_j = Σ_{f ∈ t} ∂φ_f/∂s_j · Π_{g ∈ t, g ≠ f} φ_g        (product rule)
//   ∂p_v/∂s_j = Σ_t ∂w_t/∂s_j · offset_t(v)
//   ∂m/∂s_j   = Σ_v ∂m/∂p_v · ∂p_v/∂s_j = Σ_t ∂w_t/∂s_j · (Σ_{v ∈ t} ∂m/∂p_v · offset_t(v)).
//
// Kinks. The factors are max/min of linear functions (max(0, 2x − 1), max(0, v), age branches at
// 0.5 ...), and the defaults sit on kinks (macros 0.5, modifiers 0). Every derivative here is by
// default the RIGHT-hand one, lim_{h→0+} (φ(s + h) − φ(s)) / h: the slope seen when the slider
// increases. At a kink that is the slope of the piece on the right (at macro 0.5: ∂maxweight = 2,
// ∂minweight = 0, ∂averageweight = −2; at modifier 0: ∂incr = 1, ∂decr = 0), consistent with
// evaluateFactors, whose branches put the kink point on the right piece (age ≥ 0.5 uses the adult
// rule). The left-hand derivatives are there too (WeightDerivatives::leftDerivative, the `left`
// columns of measurementJacobian) for solvers that handle kinks as breakpoints (kinks()).
//
// Alignment. build() puts the feet on the floor and centres the body (alignToFloor), a translation
// that depends on the sliders. Every measurement is translation invariant (heights are taken
// from the body's lowest vertex, girth planes from landmarks, volume of a closed mesh), so its
// vertex gradient sums to zero over the vertices and the translation term Σ_v ∂m/∂p_v · ∂c/∂s
// vanishes: ∂p/∂s is taken before alignment, and the measurement Jacobian is exact for the
// aligned bodies build() returns. vertexDerivative() is therefore the derivative of the
// unaligned blend; add the (uniform) alignment shift's derivative if you need raw coordinates.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "bodyfit/body_basis.h"
#include "bodyfit/halfedge.h"
#include "bodyfit/measure.h"
#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit {

// Target weights and their one-sided derivatives, sparse by target (CSR): the derivatives of
// target t are entries [rowStart[t], rowStart[t + 1]) of slider / derivative / leftDerivative.
struct WeightDerivatives {
  std::vector<double> weights;         // per target, exactly BodyBasis::targetWeights
  std::vector<uint32_t> rowStart;      // targets + 1 entries
  std::vector<uint32_t> slider;        // index into BodyBasis::sliders()
  std::vector<double> derivative;      // ∂w_t/∂s_slider, right-hand (the default everywhere)
  std::vector<double> leftDerivative;  // left-hand; differs from the right one only at kinks

  // ∂w_t/∂s_j, right-hand (or left-hand); 0 when not stored.
  double at(std::size_t t, uint32_t j, bool left = false) const;
};

// What measurementJacobian() returns.
struct MeasurementJacobian {
  Mesh body;                   // the aligned body for these sliders (identical to build())
  std::vector<double> values;  // every measurement, in definition order
  Eigen::MatrixXd jacobian;    // measurements × free sliders: ∂m_i/∂θ_k (right-hand)
};

// Precompiled factor rules of one basis, for fast weights, bodies and derivatives. Holds a
// pointer to `basis`, which must outlive it. Thread-safe: every method is const and keeps no
// state between calls.
class BodyJacobian {
 public:
  // InvalidArgument when a factor name is not one evaluateFactors knows (a corrupt basis).
  static Result<BodyJacobian> create(const BodyBasis& basis);

  const BodyBasis& basis() const { return *basis_; }
  std::size_t sliderCount() const { return basis_->sliders().size(); }
  // Index of a slider by name, or −1.
  int sliderIndex(const std::string& name) const;

  // Complete slider values in sliders() order: defaults overridden by `values`, checked like
  // BodyBasis::checkSliders.
  Result<std::vector<double>> sliderVector(const SliderValues& values) const;
  // The inverse: every slider by name.
  SliderValues sliderValues(const std::vector<double>& sliders) const;

  // One factor's one-sided derivatives with respect to one slider.
  struct FactorDerivative {
    uint32_t slider;
    double right, left;
  };
  // Factor values (exactly evaluateFactors) and their one-sided derivatives with respect to the
  // sliders each depends on. Precondition: sliders.size() == sliderCount() and values in range.
  void factors(const std::vector<double>& sliders, std::vector<double>& value,
               std::vector<std::vector<FactorDerivative>>* derivative) const;

  // Where a slider's factors have kinks (modifiers 0, [0, 1] macros 0.5, age 0.1875, 1/5.333,
  // 0.5), ascending: between two consecutive kinks every target weight is a polynomial in it.
  std::vector<double> kinks(uint32_t slider) const;

  // Target weights (bit-identical to BodyBasis::targetWeights) and ∂w/∂s for every slider.
  WeightDerivatives weightDerivatives(const std::vector<double>& sliders) const;

  // The body, bit-identical to BodyBasis::build(sliderValues(sliders)), without name lookups.
  Mesh build(const std::vector<double>& sliders) const;

  // ∂p/∂s_j of the unaligned blend, xyz per vertex (3V values, mm per slider unit).
  std::vector<double> vertexDerivative(const WeightDerivatives& d, uint32_t j) const;

  // How girth gradients are taken. Measurer::measureDetailed holds the cut parameters t fixed
  // (kFrozenCut: the cut points ride on the surface); the girth itself keeps its plane at the
  // landmarks while the surface slides through it. kMovingCut differentiates that: t(p_a, p_b,
  // plane) and the plane (origin landmark + offset along the normal; normal from the axis or
  // "through" landmarks) move with the vertices, hull membership and loop choice held fixed. It
  // is the derivative of Measurer::measure's girth wherever the hull does not change, and what
  // a least-squares fit needs: with the frozen cut, entries were off by 10–100 % (thigh girth vs
  // age, shoulder girth vs height) and Levenberg–Marquardt stalled.
  enum class GirthGradient { kMovingCut, kFrozenCut };

  // Values and ∂m/∂θ for the free sliders θ = sliders[free[k]], measured on build(sliders)
  // with Measurer::measureDetailed. Column k is right-hand unless (*left)[k] is true; a slider
  // may be listed twice to get both sides at a kink. Errors are the measurer's (a girth plane
  // that misses the body: NoIntersection).
  Result<MeasurementJacobian> measurementJacobian(const Measurer& measurer,
                                                  const std::vector<double>& sliders,
                                                  const std::vector<uint32_t>& free,
                                                  GirthGradient girths = GirthGradient::kMovingCut,
                                                  const std::vector<bool>* left = nullptr) const;

  // The moving-cut gradient ∂girth/∂p_v of girth `index`, from the plane and hull that
  // measureDetailed(body, …, explain = true) reported in `result` (see GirthGradient).
  // InvalidArgument when `index` is not a girth or a hull point is not on the cut.
  Result<SparseGradient> movingCutGradient(const Measurer& measurer, const Mesh& body, int index,
                                           const MeasurementResult& result) const;

  // Rule of one factor (public for the implementation file's helpers; not for callers).
  struct FactorRule {
    enum class Kind {
      kIncr,
      kDecr,  // simple modifier sides
      kMale,
      kFemale,  // gender
      kBaby,
      kChild,
      kYoung,
      kOld,   // age
      kRace,  // slider / (african + asian + caucasian)
      kMin,
      kAverage,
      kMax,  // min / average / max of a [0, 1] slider
    };
    Kind kind = Kind::kIncr;
    uint32_t slider = 0;  // the slider it reads (kRace: its own ethnicity)
  };

 private:
  explicit BodyJacobian(const BodyBasis& basis) : basis_(&basis) {}
  const BodyBasis* basis_;
  HalfedgeMesh topology_;  // of the template, for re-cutting girths
  std::vector<FactorRule> rules_;
  uint32_t african_ = 0, asian_ = 0, caucasian_ = 0;  // slider indices (kRace)
};

}  // namespace bodyfit
