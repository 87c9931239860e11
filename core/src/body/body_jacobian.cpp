// Derivatives of MakeHuman's mixing rules (macro_weights.cpp restates them from
// ../shared/docs/MAKEHUMAN.md) and the chain rule to measurements. Right-hand derivatives
// throughout: see body_jacobian.h.
#include "bodyfit/body_jacobian.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace bodyfit {
namespace {

using Rule = BodyJacobian::FactorRule;
using Kind = Rule::Kind;

// A value and its right-hand derivative with respect to one slider.
struct Dual {
  double v, d;
};

// max with the right-hand derivative: at a tie the larger slope wins (it is the larger function
// just to the right). The value is exactly std::max, so factors match evaluateFactors bit for bit.
Dual maxR(Dual a, Dual b) {
  if (a.v > b.v) return a;
  if (b.v > a.v) return b;
  return {std::max(a.v, b.v), std::max(a.d, b.d)};
}
Dual minR(Dual a, Dual b) {
  if (a.v < b.v) return a;
  if (b.v < a.v) return b;
  return {std::min(a.v, b.v), std::min(a.d, b.d)};
}

// The min / average / max triple of a [0, 1] slider (macro_weights.cpp minAverageMax).
Dual triple(Kind kind, double x) {
  const Dual max = maxR({0.0, 0.0}, {2 * x - 1, 2.0});
  const Dual min = maxR({0.0, 0.0}, {1 - 2 * x, -2.0});
  if (kind == Kind::kMax) return max;
  if (kind == Kind::kMin) return min;
  const Dual m = maxR(max, min);
  return {1 - m.v, -m.d};
}

// The age factors (macro_weights.cpp ageFactors), including the child branch below 0.5.
Dual age(Kind kind, double a) {
  if (a < 0.5) {
    const Dual young = maxR({0.0, 0.0}, {3.2 * (a - 0.1875), 3.2});
    switch (kind) {
      case Kind::kBaby:
        return maxR({0.0, 0.0}, {1 - 5.333 * a, -5.333});
      case Kind::kChild: {
        const Dual q = minR({1.0, 0.0}, {5.333 * a, 5.333});
        return maxR({0.0, 0.0}, {q.v - young.v, q.d - young.d});
      }
      case Kind::kYoung:
        return young;
      default:
        return {0.0, 0.0};
    }
  }
  const double old = 2 * a - 1;
  switch (kind) {
    case Kind::kOld:
      return {old, 2.0};
    case Kind::kYoung:
      return {1 - old, -2.0};
    default:
      return {0.0, 0.0};
  }
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() > suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

double WeightDerivatives::at(std::size_t t, uint32_t j) const {
  for (uint32_t e = rowStart[t]; e < rowStart[t + 1]; ++e)
    if (slider[e] == j) return derivative[e];
  return 0.0;
}

int BodyJacobian::sliderIndex(const std::string& name) const {
  const auto& sliders = basis_->sliders();
  for (std::size_t i = 0; i < sliders.size(); ++i)
    if (sliders[i].name == name) return static_cast<int>(i);
  return -1;
}

Result<BodyJacobian> BodyJacobian::create(const BodyBasis& basis) {
  BodyJacobian jac(basis);
  auto need = [&](const std::string& name, uint32_t& out) {
    const int i = jac.sliderIndex(name);
    if (i < 0) return false;
    out = static_cast<uint32_t>(i);
    return true;
  };
  const bool haveMacros = need("african", jac.african_) && need("asian", jac.asian_) &&
                          need("caucasian", jac.caucasian_);
  uint32_t gender = 0, ageSlider = 0;
  const bool haveGenderAge = need("gender", gender) && need("age", ageSlider);
  for (const std::string& f : basis.factors()) {
    Rule rule;
    auto bad = [&] {
      return Status(ErrorCode::kInvalidArgument, "body jacobian: unknown factor '" + f + "'");
    };
    const std::size_t colon = f.rfind(':');
    if (colon != std::string::npos) {
      const std::string side = f.substr(colon + 1);
      if (!need(f.substr(0, colon), rule.slider) || (side != "incr" && side != "decr"))
        return bad();
      rule.kind = side == "incr" ? Kind::kIncr : Kind::kDecr;
      jac.rules_.push_back(rule);
      continue;
    }
    if (!haveMacros || !haveGenderAge) return bad();
    static const std::pair<const char*, Kind> kNamed[] = {
        {"male", Kind::kMale},   {"female", Kind::kFemale}, {"baby", Kind::kBaby},
        {"child", Kind::kChild}, {"young", Kind::kYoung},   {"old", Kind::kOld}};
    bool found = false;
    for (const auto& [name, kind] : kNamed)
      if (f == name) {
        rule.kind = kind;
        rule.slider = (kind == Kind::kMale || kind == Kind::kFemale) ? gender : ageSlider;
        found = true;
      }
    if (!found && (f == "african" || f == "asian" || f == "caucasian")) {
      rule.kind = Kind::kRace;
      rule.slider = f == "african" ? jac.african_ : f == "asian" ? jac.asian_ : jac.caucasian_;
      found = true;
    }
    if (!found) {
      // The families of evaluateFactors: "<min|average|max><suffix>", first suffix that matches.
      static const std::pair<const char*, const char*> kFamilies[] = {{"muscle", "muscle"},
                                                                      {"weight", "weight"},
                                                                      {"height", "height"},
                                                                      {"cup", "breastsize"},
                                                                      {"firmness", "breastfirmness"}};
      for (const auto& [suffix, slider] : kFamilies) {
        if (!endsWith(f, suffix)) continue;
        const std::string level = f.substr(0, f.size() - std::string(suffix).size());
        if (!need(slider, rule.slider)) break;
        if (level == "min") rule.kind = Kind::kMin, found = true;
        if (level == "average") rule.kind = Kind::kAverage, found = true;
        if (level == "max") rule.kind = Kind::kMax, found = true;
        break;
      }
    }
    if (!found && need("proportions", rule.slider)) {
      if (f == "uncommonproportions") rule.kind = Kind::kMin, found = true;
      if (f == "regularproportions") rule.kind = Kind::kAverage, found = true;
      if (f == "idealproportions") rule.kind = Kind::kMax, found = true;
    }
    if (!found) return bad();
    jac.rules_.push_back(rule);
  }
  return jac;
}

Result<std::vector<double>> BodyJacobian::sliderVector(const SliderValues& values) const {
  BODYFIT_RETURN_IF_ERROR(basis_->checkSliders(values));
  std::vector<double> out;
  out.reserve(sliderCount());
  for (const SliderInfo& s : basis_->sliders()) {
    auto it = values.find(s.name);
    out.push_back(it == values.end() ? s.defaultValue : it->second);
  }
  if (!(out[african_] + out[asian_] + out[caucasian_] > 0))
    return Status(ErrorCode::kInvalidArgument,
                  "at least one of african, asian, caucasian must be > 0");
  return out;
}

SliderValues BodyJacobian::sliderValues(const std::vector<double>& sliders) const {
  SliderValues values;
  for (std::size_t i = 0; i < sliders.size() && i < sliderCount(); ++i)
    values[basis_->sliders()[i].name] = sliders[i];
  return values;
}

void BodyJacobian::factors(const std::vector<double>& s, std::vector<double>& value,
                           std::vector<std::vector<std::pair<uint32_t, double>>>* derivative) const {
  value.resize(rules_.size());
  if (derivative) derivative->assign(rules_.size(), {});
  const double raceSum = s[african_] + s[asian_] + s[caucasian_];
  for (std::size_t f = 0; f < rules_.size(); ++f) {
    const Rule& r = rules_[f];
    const double x = s[r.slider];
    Dual out{0.0, 0.0};
    switch (r.kind) {
      case Kind::kIncr:
        out = maxR({0.0, 0.0}, {x, 1.0});
        break;
      case Kind::kDecr:
        out = maxR({0.0, 0.0}, {-x, -1.0});
        break;
      case Kind::kMale:
        out = {x, 1.0};
        break;
      case Kind::kFemale:
        out = {1 - x, -1.0};
        break;
      case Kind::kBaby:
      case Kind::kChild:
      case Kind::kYoung:
      case Kind::kOld:
        out = age(r.kind, x);
        break;
      case Kind::kRace: {
        value[f] = x / raceSum;
        if (derivative) {
          // ∂(x / S)/∂x = 1/S − x/S², ∂/∂(other) = −x/S²: smooth, no kink.
          const double dOther = -x / (raceSum * raceSum);
          for (uint32_t j : {african_, asian_, caucasian_})
            (*derivative)[f].emplace_back(j, j == r.slider ? 1 / raceSum + dOther : dOther);
        }
        continue;
      }
      case Kind::kMin:
      case Kind::kAverage:
      case Kind::kMax:
        out = triple(r.kind, x);
        break;
    }
    value[f] = out.v;
    if (derivative && out.d != 0) (*derivative)[f].emplace_back(r.slider, out.d);
  }
}

WeightDerivatives BodyJacobian::weightDerivatives(const std::vector<double>& sliders) const {
  std::vector<double> phi;
  std::vector<std::vector<std::pair<uint32_t, double>>> dphi;
  factors(sliders, phi, &dphi);
  const auto& targets = basis_->targets();
  WeightDerivatives out;
  out.weights.reserve(targets.size());
  out.rowStart.reserve(targets.size() + 1);
  out.rowStart.push_back(0);
  std::vector<std::pair<uint32_t, double>> row;
  for (const MorphTarget& t : targets) {
    double w = t.factorIds.empty() ? 0.0 : 1.0;  // exactly BodyBasis::targetWeights
    for (uint32_t f : t.factorIds) w *= phi[f];
    out.weights.push_back(w);
    row.clear();
    for (std::size_t a = 0; a < t.factorIds.size(); ++a) {
      const auto& d = dphi[t.factorIds[a]];
      if (d.empty()) continue;
      double others = 1.0;
      for (std::size_t b = 0; b < t.factorIds.size(); ++b)
        if (b != a) others *= phi[t.factorIds[b]];
      if (others == 0) continue;
      for (const auto& [j, dj] : d) {
        auto it = std::find_if(row.begin(), row.end(), [&](const auto& e) { return e.first == j; });
        if (it == row.end())
          row.emplace_back(j, dj * others);
        else
          it->second += dj * others;
      }
    }
    std::sort(row.begin(), row.end());
    for (const auto& [j, dj] : row) {
      if (dj == 0) continue;
      out.slider.push_back(j);
      out.derivative.push_back(dj);
    }
    out.rowStart.push_back(static_cast<uint32_t>(out.slider.size()));
  }
  return out;
}

Mesh BodyJacobian::build(const std::vector<double>& sliders) const {
  // The same arithmetic in the same order as BodyBasis::build, so the bytes agree.
  std::vector<double> phi;
  factors(sliders, phi, nullptr);
  const Mesh& base = basis_->templateMesh();
  std::vector<double> acc(base.positions.begin(), base.positions.end());
  for (const MorphTarget& target : basis_->targets()) {
    double w = target.factorIds.empty() ? 0.0 : 1.0;
    for (uint32_t f : target.factorIds) w *= phi[f];
    if (w == 0) continue;
    const double s = w * basis_->offsetScaleMm();
    for (std::size_t k = 0; k < target.vertices.size(); ++k) {
      double* p = &acc[3 * target.vertices[k]];
      for (int c = 0; c < 3; ++c) p[c] += s * target.offsets[3 * k + c];
    }
  }
  Mesh body{std::vector<float>(acc.begin(), acc.end()), base.indices};
  alignToFloor(body);
  return body;
}

std::vector<double> BodyJacobian::vertexDerivative(const WeightDerivatives& d, uint32_t j) const {
  std::vector<double> out(basis_->templateMesh().positions.size(), 0.0);
  const auto& targets = basis_->targets();
  for (std::size_t t = 0; t < targets.size(); ++t) {
    const double dw = d.at(t, j);
    if (dw == 0) continue;
    const double s = dw * basis_->offsetScaleMm();
    const MorphTarget& target = targets[t];
    for (std::size_t k = 0; k < target.vertices.size(); ++k)
      for (int c = 0; c < 3; ++c) out[3 * target.vertices[k] + c] += s * target.offsets[3 * k + c];
  }
  return out;
}

Result<MeasurementJacobian> BodyJacobian::measurementJacobian(
    const Measurer& measurer, const std::vector<double>& sliders,
    const std::vector<uint32_t>& free) const {
  MeasurementJacobian out;
  out.body = build(sliders);
  BODYFIT_ASSIGN_OR_RETURN(std::vector<MeasurementResult> results,
                           measurer.measureDetailed(out.body, /*gradients=*/true, false));
  const std::size_t m = results.size();
  const std::size_t n = free.size();
  const std::size_t vertexCount = out.body.vertexCount();
  out.values.reserve(m);
  for (const MeasurementResult& r : results) out.values.push_back(r.value);
  out.jacobian = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(n));

  // Column of each slider in θ (−1: not free).
  std::vector<int> column(sliderCount(), -1);
  for (std::size_t k = 0; k < n; ++k) column[free[k]] = static_cast<int>(k);

  // Gradients indexed by vertex: dense measurements (volume touches every vertex) as xyz arrays,
  // sparse ones as a per-vertex CSR list of (measurement, ∂m/∂p_v).
  std::vector<std::size_t> denseIds;
  std::vector<std::vector<double>> dense;
  std::vector<uint32_t> start(vertexCount + 1, 0);
  for (std::size_t i = 0; i < m; ++i) {
    const SparseGradient& g = results[i].gradient;
    if (g.vertices.size() * 4 > vertexCount) {
      denseIds.push_back(i);
      std::vector<double> d(3 * vertexCount, 0.0);
      for (std::size_t k = 0; k < g.vertices.size(); ++k)
        for (int c = 0; c < 3; ++c) d[3 * g.vertices[k] + c] += g.d[k][c];
      dense.push_back(std::move(d));
    } else {
      for (uint32_t v : g.vertices) ++start[v + 1];
    }
  }
  for (std::size_t v = 0; v < vertexCount; ++v) start[v + 1] += start[v];
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  std::vector<uint32_t> entryMeasurement(start.back());
  std::vector<Eigen::Vector3d> entryGradient(start.back());
  for (std::size_t i = 0; i < m; ++i) {
    if (std::find(denseIds.begin(), denseIds.end(), i) != denseIds.end()) continue;
    const SparseGradient& g = results[i].gradient;
    for (std::size_t k = 0; k < g.vertices.size(); ++k) {
      const uint32_t e = fill[g.vertices[k]]++;
      entryMeasurement[e] = static_cast<uint32_t>(i);
      entryGradient[e] = g.d[k];
    }
  }

  // Per target: c_i = Σ_{v ∈ t} ∂m_i/∂p_v · offset_t(v), then J[:, k] += c · ∂w_t/∂θ_k.
  const WeightDerivatives wd = weightDerivatives(sliders);
  const auto& targets = basis_->targets();
  const double scale = basis_->offsetScaleMm();
  Eigen::VectorXd c(static_cast<Eigen::Index>(m));
  for (std::size_t t = 0; t < targets.size(); ++t) {
    bool needed = false;
    for (uint32_t e = wd.rowStart[t]; e < wd.rowStart[t + 1] && !needed; ++e)
      needed = column[wd.slider[e]] >= 0;
    if (!needed) continue;
    const MorphTarget& target = targets[t];
    c.setZero();
    for (std::size_t k = 0; k < target.vertices.size(); ++k) {
      const uint32_t v = target.vertices[k];
      const Eigen::Vector3d o(target.offsets[3 * k], target.offsets[3 * k + 1],
                              target.offsets[3 * k + 2]);
      for (std::size_t q = 0; q < denseIds.size(); ++q) {
        const double* g = &dense[q][3 * v];
        c[static_cast<Eigen::Index>(denseIds[q])] += g[0] * o[0] + g[1] * o[1] + g[2] * o[2];
      }
      for (uint32_t e = start[v]; e < start[v + 1]; ++e) c[entryMeasurement[e]] += entryGradient[e].dot(o);
    }
    c *= scale;
    for (uint32_t e = wd.rowStart[t]; e < wd.rowStart[t + 1]; ++e) {
      const int col = column[wd.slider[e]];
      if (col >= 0) out.jacobian.col(col) += wd.derivative[e] * c;
    }
  }
  return out;
}

}  // namespace bodyfit
