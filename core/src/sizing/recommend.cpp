// recommendSize (docs/size-recommendation.md): the posterior Gaussian over the catalogue given the
// entered values and their measuring noise, posterior draws of the chart's dimensions (so
// correlated girths move together), each draw's best size by a weighted cost, and the verdicts read
// off the posterior.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "bodyfit/sizing.h"
#include "sizing/json_fields.h"

namespace bodyfit {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Draws behind each probability (their standard error is ≤ 1.1 percentage points) and behind each
// ask-next look-ahead, which only has to rank the candidates.
constexpr int kDraws = 2000;
constexpr int kLookAheadDraws = 400;
// A fit preference moves every interval by this share of its dimension's usual width: up for
// tight (the same body then takes a size down), down for loose.
constexpr double kFitShift = 0.5;
// Cost outside an interval, per usual width squared: a garment too tight costs more than one as
// much too loose. Inside, a faint pull to the middle breaks ties between overlapping ranges.
constexpr double kTightPenalty = 1.5, kLoosePenalty = 1.0, kCentrePull = 0.01;
// "Between two sizes" when the runner-up is at least this share of the best's probability.
constexpr double kBetweenRatio = 0.5;
// A zone more than this share of a usual width beyond its interval is tight / loose, not slightly.
constexpr double kClearlyOutside = 0.5;
// Inside an interval, the outer 15 % on either side reads as slightly tight / slightly loose.
constexpr double kEdgeShare = 0.15;
// Ask-next skips a measurement that explains under this share of every chart dimension's variance.
constexpr double kMinExplained = 0.01;
// How many candidates get the look-ahead (the rest explain less of the chart).
constexpr std::size_t kLookAheadCandidates = 4;
// Probabilists' Gauss–Hermite nodes and weights (3 points, exact for polynomials to degree 5):
// E[f(t)], t ~ N(0, 1). Enough to rank the candidates.
constexpr double kNodes[] = {-1.7320508075688772, 0.0, 1.7320508075688772};
constexpr double kNodeWeights[] = {1.0 / 6, 2.0 / 3, 1.0 / 6};

// Standard normal draws from a fixed seed: splitmix64 and Box–Muller, written here so native and
// wasm builds draw the same numbers (std::normal_distribution differs between standard libraries).
MatrixXd standardNormals(int rows, int cols) {
  uint64_t state = 0x9E3779B97F4A7C15ull;
  auto uniform = [&state] {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);  // (0, 1)
  };
  MatrixXd z(rows, cols);
  for (Eigen::Index i = 0; i < z.size(); i += 2) {
    const double r = std::sqrt(-2.0 * std::log(uniform())), a = 6.283185307179586 * uniform();
    z.data()[i] = r * std::cos(a);
    if (i + 1 < z.size()) z.data()[i + 1] = r * std::sin(a);
  }
  return z;
}

// The fixed draws, one row per draw and a column per chart dimension (a chart has at most 16).
const MatrixXd& draws() {
  static const MatrixXd z = standardNormals(kDraws, 16);
  return z;
}

// A chart's intervals as the engine uses them: the fit preference's shift and the stretch applied,
// and each dimension's usual width (the median width of its closed intervals).
struct Layout {
  std::vector<int> index;                           // chart dimension → model measurement
  VectorXd weight, width;                           // per dimension
  std::vector<std::vector<BodyInterval>> interval;  // [size][dimension]
};

double medianWidth(const SizeChart& chart, std::size_t d) {
  std::vector<double> widths;
  for (const ChartSize& s : chart.sizes)
    if (s.body[d].lo && s.body[d].hi) widths.push_back(*s.body[d].hi - *s.body[d].lo);
  if (widths.empty()) return 0;
  std::sort(widths.begin(), widths.end());
  return widths[widths.size() / 2];
}

Layout layout(const SizingModel& model, const SizeChart& chart, FitPreference fit) {
  const std::size_t dims = chart.dimensions.size();
  Layout l;
  l.weight.resize(static_cast<Eigen::Index>(dims));
  l.width.resize(static_cast<Eigen::Index>(dims));
  const double primaryWidth = medianWidth(chart, static_cast<std::size_t>(chart.primary));
  for (std::size_t d = 0; d < dims; ++d) {
    l.index.push_back(model.index(chart.dimensions[d].measurement));
    l.weight[static_cast<Eigen::Index>(d)] = chart.dimensions[d].weight;
    const double w = medianWidth(chart, d);
    // A dimension with no closed interval borrows the primary's width, or 40 mm (ISO 8559-3's
    // usual girth step) when even the primary has none.
    l.width[static_cast<Eigen::Index>(d)] = w > 0 ? w : primaryWidth > 0 ? primaryWidth : 40.0;
  }
  const double direction = fit == FitPreference::kTight ? 1 : fit == FitPreference::kLoose ? -1 : 0;
  for (const ChartSize& s : chart.sizes) {
    std::vector<BodyInterval> row = s.body;
    for (std::size_t d = 0; d < dims; ++d) {
      const double shift = direction * kFitShift * l.width[static_cast<Eigen::Index>(d)];
      if (row[d].lo) *row[d].lo += shift;
      if (row[d].hi) *row[d].hi = (*row[d].hi + shift) * (1 + s.stretch);
    }
    l.interval.push_back(std::move(row));
  }
  return l;
}

// The posterior Gaussian of every measurement given the entered values with their noise.
struct Posterior {
  VectorXd mean;
  MatrixXd cov;
};

Posterior condition(const SizingModel& model, const std::vector<int>& given, const VectorXd& values,
                    const VectorXd& noiseSd) {
  const MatrixXd& cov = model.covariance();
  Posterior p{model.mean(), cov};
  if (given.empty()) return p;
  const Eigen::Index n = static_cast<Eigen::Index>(given.size());
  MatrixXd sss = cov(given, given);
  VectorXd ds(n);
  for (Eigen::Index a = 0; a < n; ++a) {
    // A tiny jitter keeps exact entries of nearly collinear measurements solvable.
    sss(a, a) += noiseSd[a] * noiseSd[a] + 1e-9 * cov(given[a], given[a]);
    ds[a] = values[a] - model.mean()[given[a]];
  }
  const MatrixXd sxs = cov(Eigen::all, given);
  const Eigen::LDLT<MatrixXd> solver(sss);
  p.mean += sxs * solver.solve(ds);
  p.cov -= sxs * solver.solve(sxs.transpose());
  p.cov = 0.5 * (p.cov + p.cov.transpose());
  return p;
}

// A lower-triangular L with L Lᵀ = cov (the chart block), tolerant of zero variance (an exact
// entry).
MatrixXd choleskyFactor(const MatrixXd& cov) {
  MatrixXd c = cov;
  c.diagonal().array() += 1e-6;
  return Eigen::LLT<MatrixXd>(c).matrixL();
}

// For draws x = mean + L z (z the fixed normals' first `count` rows): how often each in-stock size
// is the best, and per size and zone the mean cost and the share of draws inside the interval.
struct DrawStats {
  std::vector<double> probability;        // per size
  std::vector<std::vector<double>> cost;  // [size][dimension], mean over draws
  std::vector<std::vector<double>> inside;
};

// One zone's interval in the form the inner loop reads: open ends as ±infinity, and the middle and
// half width of the pull (an open interval's pull uses a usual width from its closed end, so it
// never beats a closed interval only by being open).
struct ZoneBound {
  double lo, hi, mid, invHalf;
};

std::vector<ZoneBound> zoneBounds(const Layout& l) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<ZoneBound> bounds;
  for (const std::vector<BodyInterval>& row : l.interval)
    for (std::size_t d = 0; d < row.size(); ++d) {
      const BodyInterval& v = row[d];
      const double width = l.width[static_cast<Eigen::Index>(d)];
      const double lo = v.lo ? *v.lo : *v.hi - width, hi = v.hi ? *v.hi : *v.lo + width;
      bounds.push_back({v.lo ? *v.lo : -inf, v.hi ? *v.hi : inf, 0.5 * (lo + hi), 2 / (hi - lo)});
    }
  return bounds;
}

DrawStats evaluateDraws(const Layout& l, const VectorXd& mean, const MatrixXd& factor,
                        const std::vector<bool>& inStock, int count, bool zoneStats) {
  const std::size_t sizes = l.interval.size();
  const auto dims = static_cast<std::size_t>(mean.size());
  const std::vector<ZoneBound> bounds = zoneBounds(l);
  const VectorXd weight = l.weight / l.weight.sum();
  const VectorXd invWidth = l.width.cwiseInverse();
  const MatrixXd x =
      (draws().topLeftCorner(count, mean.size()) * factor.transpose()).rowwise() + mean.transpose();
  DrawStats out;
  out.probability.assign(sizes, 0);
  std::vector<double> cost(zoneStats ? sizes * dims : 0), inside(cost.size());
  for (Eigen::Index i = 0; i < count; ++i) {
    int best = -1;
    double bestCost = 0;
    for (std::size_t s = 0; s < sizes; ++s) {
      if (!inStock[s] && !zoneStats) continue;
      double total = 0;
      for (std::size_t d = 0; d < dims; ++d) {
        const ZoneBound& b = bounds[s * dims + d];
        const double v = x(i, static_cast<Eigen::Index>(d));
        const auto e = static_cast<Eigen::Index>(d);
        double c;
        if (v > b.hi) {
          c = (v - b.hi) * invWidth[e];
          c *= kTightPenalty * c;
        } else if (v < b.lo) {
          c = (b.lo - v) * invWidth[e];
          c *= kLoosePenalty * c;
        } else {
          c = (v - b.mid) * b.invHalf;
          c *= kCentrePull * c;
          if (zoneStats) inside[s * dims + d] += 1;
        }
        if (zoneStats) cost[s * dims + d] += c;
        total += weight[e] * c;
      }
      if (inStock[s] && (best < 0 || total < bestCost)) {
        best = static_cast<int>(s);
        bestCost = total;
      }
    }
    out.probability[static_cast<std::size_t>(best)] += 1;
  }
  for (double& p : out.probability) p /= count;
  if (zoneStats)
    for (std::size_t s = 0; s < sizes; ++s) {
      out.cost.emplace_back(dims);
      out.inside.emplace_back(dims);
      for (std::size_t d = 0; d < dims; ++d) {
        out.cost[s][d] = cost[s * dims + d] / count;
        out.inside[s][d] = inside[s * dims + d] / count;
      }
    }
  return out;
}

FitLevel levelOf(const BodyInterval& v, double x, double width) {
  if (v.hi && x > *v.hi)
    return x - *v.hi > kClearlyOutside * width ? FitLevel::kTight : FitLevel::kSlightlyTight;
  if (v.lo && x < *v.lo)
    return *v.lo - x > kClearlyOutside * width ? FitLevel::kLoose : FitLevel::kSlightlyLoose;
  if (v.lo && v.hi) {
    const double u = (x - *v.lo) / (*v.hi - *v.lo);
    if (u > 1 - kEdgeShare) return FitLevel::kSlightlyTight;
    if (u < kEdgeShare) return FitLevel::kSlightlyLoose;
  }
  return FitLevel::kGood;
}

// Ask next: the askable, unentered measurements ranked by the expected top-size probability once
// their answer (predicted with its entry noise) is known, by Gauss–Hermite over the answer. Only
// the kLookAheadCandidates that explain most of the chart's variance (weighted by zone) get the
// look-ahead, and only over the sizes the draws reach now and their neighbours: one more answer
// does not make a size two steps away the best.
std::vector<AskNext> rankAskNext(const SizingModel& model, const SizeRequest& request,
                                 const Layout& l, const Posterior& post, const DrawStats& stats,
                                 const std::vector<bool>& inStock) {
  const std::size_t sizes = stats.probability.size(), dims = l.index.size();
  std::vector<bool> reachable(sizes, false);
  for (std::size_t s = 0; s < sizes; ++s)
    for (std::size_t t = s == 0 ? 0 : s - 1; t <= s + 1 && t < sizes; ++t)
      reachable[t] = reachable[t] || (stats.probability[s] > 0 && inStock[t]);
  const VectorXd mean = post.mean(l.index);
  const MatrixXd cov = post.cov(l.index, l.index);
  struct Candidate {
    std::size_t index;
    double variance;  // of the answer
    VectorXd cross;   // its covariance with the chart's dimensions
    double score;     // weighted share of the chart's variance it explains
  };
  std::vector<Candidate> candidates;
  for (std::size_t j = 0; j < model.measurements().size(); ++j) {
    const SizingMeasurement& m = model.measurements()[j];
    if (!m.askable || request.entered.count(m.name)) continue;
    const auto jj = static_cast<Eigen::Index>(j);
    const double sd = request.entrySdOverride >= 0 ? request.entrySdOverride : m.entrySd;
    Candidate c{j, post.cov(jj, jj) + sd * sd, VectorXd(static_cast<Eigen::Index>(dims)), 0};
    if (!(c.variance > 0)) continue;
    double most = 0;
    for (std::size_t d = 0; d < dims; ++d) {
      const auto e = static_cast<Eigen::Index>(d);
      c.cross[e] = post.cov(l.index[d], jj);
      if (!(cov(e, e) > 0)) continue;
      const double explained = c.cross[e] * c.cross[e] / (c.variance * cov(e, e));
      most = std::max(most, explained);
      c.score += l.weight[e] * explained;
    }
    if (most >= kMinExplained) candidates.push_back(std::move(c));
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  if (candidates.size() > kLookAheadCandidates) candidates.resize(kLookAheadCandidates);
  std::vector<AskNext> ranked;
  for (const Candidate& c : candidates) {
    const MatrixXd factor = choleskyFactor(cov - c.cross * c.cross.transpose() / c.variance);
    double expected = 0;
    for (std::size_t n = 0; n < std::size(kNodes); ++n) {
      const VectorXd shifted = mean + c.cross * (kNodes[n] / std::sqrt(c.variance));
      const DrawStats look = evaluateDraws(l, shifted, factor, reachable, kLookAheadDraws, false);
      expected +=
          kNodeWeights[n] * *std::max_element(look.probability.begin(), look.probability.end());
    }
    ranked.push_back({model.measurements()[c.index].name, expected});
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const AskNext& a, const AskNext& b) {
    return a.expectedTopProbability > b.expectedTopProbability;
  });
  if (ranked.size() > 3) ranked.resize(3);
  return ranked;
}

Status checkRequest(const SizingModel& model, const SizeChart& chart, const SizeRequest& request,
                    std::vector<int>& given, VectorXd& values, VectorXd& noiseSd,
                    std::vector<bool>& inStock) {
  if (chart.sex != "unisex" && chart.sex != model.sex())
    return Status(ErrorCode::kInvalidArgument,
                  "the chart is for " + chart.sex + " bodies, the sizing model is " + model.sex());
  // A chart is checked against the catalogue of the model that parsed it; another model's may lack
  // its dimensions (the JS API lets a chart meet any sizing model).
  for (const ChartDimension& d : chart.dimensions)
    if (model.index(d.measurement) < 0)
      return Status(ErrorCode::kInvalidArgument, "the chart's dimension '" + d.measurement +
                                                     "' is not a measurement of the sizing model");
  for (const auto& [name, value] : request.entered) {
    const int i = model.index(name);
    if (i < 0) return Status(ErrorCode::kInvalidArgument, "unknown measurement '" + name + "'");
    const SizingMeasurement& m = model.measurements()[static_cast<std::size_t>(i)];
    if (!std::isfinite(value) || value < m.min || value > m.max)
      return Status(ErrorCode::kMeasurementOutOfRange,
                    name + ": " + sizing::formatNumber(value) + " " + m.unit +
                        " is outside its plausible range [" + sizing::formatNumber(m.min) + ", " +
                        sizing::formatNumber(m.max) + "] " + m.unit);
    given.push_back(i);
  }
  std::sort(given.begin(), given.end());
  values.resize(static_cast<Eigen::Index>(given.size()));
  noiseSd.resize(values.size());
  for (std::size_t a = 0; a < given.size(); ++a) {
    const SizingMeasurement& m = model.measurements()[static_cast<std::size_t>(given[a])];
    values[static_cast<Eigen::Index>(a)] = request.entered.at(m.name);
    noiseSd[static_cast<Eigen::Index>(a)] =
        request.entrySdOverride >= 0 ? request.entrySdOverride : m.entrySd;
  }
  if (!(request.entrySdOverride < 0 || std::isfinite(request.entrySdOverride)))
    return Status(ErrorCode::kInvalidArgument, "entry SD override must be finite");
  inStock.assign(chart.sizes.size(), request.inStock.empty());
  for (const std::string& label : request.inStock) {
    bool found = false;
    for (std::size_t s = 0; s < chart.sizes.size(); ++s)
      if (chart.sizes[s].label == label) inStock[s] = found = true;
    if (!found)
      return Status(ErrorCode::kInvalidArgument,
                    "in-stock size '" + label + "' is not in the chart");
  }
  return Status::ok();
}

}  // namespace

const char* fitPreferenceName(FitPreference fit) {
  switch (fit) {
    case FitPreference::kTight:
      return "tight";
    case FitPreference::kLoose:
      return "loose";
    case FitPreference::kRegular:
      break;
  }
  return "regular";
}

Result<FitPreference> parseFitPreference(const std::string& name) {
  for (FitPreference f : {FitPreference::kTight, FitPreference::kRegular, FitPreference::kLoose})
    if (name == fitPreferenceName(f)) return f;
  return Status(ErrorCode::kInvalidArgument,
                "fit preference '" + name + "' is not one of tight, regular, loose");
}

const char* fitLevelName(FitLevel level) {
  switch (level) {
    case FitLevel::kTight:
      return "tight";
    case FitLevel::kSlightlyTight:
      return "slightly_tight";
    case FitLevel::kGood:
      break;
    case FitLevel::kSlightlyLoose:
      return "slightly_loose";
    case FitLevel::kLoose:
      return "loose";
  }
  return "good";
}

Result<Recommendation> recommendSize(const SizingModel& model, const SizeChart& chart,
                                     const SizeRequest& request) {
  std::vector<int> given;
  VectorXd values, noiseSd;
  std::vector<bool> inStock;
  BODYFIT_RETURN_IF_ERROR(checkRequest(model, chart, request, given, values, noiseSd, inStock));
  const Layout l = layout(model, chart, request.fit);
  const Posterior post = condition(model, given, values, noiseSd);
  const VectorXd mean = post.mean(l.index);
  const MatrixXd cov = post.cov(l.index, l.index);
  const DrawStats stats = evaluateDraws(l, mean, choleskyFactor(cov), inStock, kDraws, true);

  Recommendation r;
  const std::size_t dims = chart.dimensions.size();
  for (std::size_t s = 0; s < chart.sizes.size(); ++s) {
    SizeFit fit{chart.sizes[s].label, stats.probability[s], inStock[s], {}};
    for (std::size_t d = 0; d < dims; ++d) {
      const auto e = static_cast<Eigen::Index>(d);
      ZoneFit z;
      z.measurement = chart.dimensions[d].measurement;
      z.entered = request.entered.count(z.measurement) > 0;
      z.predicted = mean[e];
      z.sd = std::sqrt(std::max(0.0, cov(e, e)));
      z.interval = l.interval[s][d];
      z.insideProbability = stats.inside[s][d];
      z.level = levelOf(z.interval, mean[e], l.width[e]);
      if (chart.sizes[s].garment[d]) z.ease = *chart.sizes[s].garment[d] - mean[e];
      fit.zones.push_back(std::move(z));
    }
    r.sizes.push_back(std::move(fit));
  }
  for (std::size_t s = 0; s < r.sizes.size(); ++s) {
    if (!inStock[s]) continue;
    const int i = static_cast<int>(s);
    if (r.best < 0 ||
        r.sizes[s].probability > r.sizes[static_cast<std::size_t>(r.best)].probability) {
      r.runnerUp = r.best;
      r.best = i;
    } else if (r.runnerUp < 0 ||
               r.sizes[s].probability > r.sizes[static_cast<std::size_t>(r.runnerUp)].probability) {
      r.runnerUp = i;
    }
  }
  if (r.runnerUp >= 0 && r.sizes[static_cast<std::size_t>(r.runnerUp)].probability <= 0)
    r.runnerUp = -1;
  const auto best = static_cast<std::size_t>(r.best);
  if (r.runnerUp >= 0) {
    const auto runner = static_cast<std::size_t>(r.runnerUp);
    r.between = r.sizes[runner].probability >= kBetweenRatio * r.sizes[best].probability;
    // The zone where the runner-up fits better than the best by the most (weighted).
    double most = -1;
    for (std::size_t d = 0; d < dims; ++d) {
      const double favour =
          l.weight[static_cast<Eigen::Index>(d)] * (stats.cost[best][d] - stats.cost[runner][d]);
      if (favour > most) {
        most = favour;
        r.decidingZone = chart.dimensions[d].measurement;
      }
    }
  }
  // No size fits: the predicted primary lies clearly beyond the chart's extreme interval.
  const auto p = static_cast<std::size_t>(chart.primary);
  const double width = l.width[static_cast<Eigen::Index>(p)];
  const double x = mean[static_cast<Eigen::Index>(p)];
  const BodyInterval& first = l.interval.front()[p];
  const BodyInterval& last = l.interval.back()[p];
  if (last.hi && x - *last.hi > kClearlyOutside * width)
    r.noFit = {true, "above_largest", chart.dimensions[p].measurement, x - *last.hi};
  else if (first.lo && *first.lo - x > kClearlyOutside * width)
    r.noFit = {true, "below_smallest", chart.dimensions[p].measurement, *first.lo - x};

  if (request.askNext) r.askNext = rankAskNext(model, request, l, post, stats, inStock);
  for (const SizingMeasurement& m : model.measurements()) r.names.push_back(m.name);
  r.posteriorMean = post.mean;
  r.posteriorSd = post.cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  return r;
}

}  // namespace bodyfit
