// The ANSUR-matched training population (population.h): the sliders it varies and the builder
// that draws, fits, checks and keeps its bodies. One body's fit is body_fit.cpp; the ANSUR II
// statistics and the comparison with them are ansur_match.cpp.
#include "population/population.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bodyfit/body_jacobian.h"
#include "population/body_fit.h"
#include "population/self_intersection.h"
#include "util/stopwatch.h"

namespace bodyfit::population {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using nlohmann::json;
using nlohmann::ordered_json;

constexpr uint64_t kPopulationStream = 1, kPilotStream = 2;
// Redraw r of a dropped candidate uses stream + r × this (streams stay disjoint).
constexpr uint64_t kRedrawStreamStep = 16;
// Redraw r moves the dropped draw z to √(1 − α²)·z + α·ξ with ξ ~ N(0, I): the marginal stays
// the ANSUR normal, but the replacement lands near the body it replaces, so dropping does not
// empty that part of the distribution.
constexpr double kRedrawAlpha[] = {0.35, 0.6, 0.85};
constexpr double kAgeSliderMin = 0.5, kAgeSliderMax = 0.85;
// The subject's age is drawn with its measurements, so the age slider is held near it (an age
// slider free like the others drifted to the 0.85 bound, 70 years, in half the male fits: it was
// used as one more shape knob).
constexpr double kAgePriorScale = 10;

// docs/makehuman.md §4: age slider a ≥ 0.5 is 25 + 130 (a − 0.5) years.
double ageSlider(double years) {
  return std::clamp(0.5 + (years - 25) / 130, kAgeSliderMin, kAgeSliderMax);
}

double roundTo(double x, double step) { return std::round(x / step) * step; }

// Runs fn(i) for i in [begin, end) on `threads` threads.
void parallelFor(std::size_t begin, std::size_t end, int threads,
                 const std::function<void(std::size_t)>& fn) {
  std::atomic<std::size_t> next{begin};
  auto worker = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < end;) fn(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
}

// The standard-normal draws of candidates 0..count−1 of a stream (each from its own seed, as
// runCandidate draws them), moment-matched: centred and whitened so their sample mean is exactly
// 0 and their sample covariance exactly I. The population then has ANSUR's mean and covariance
// up to what fitting and dropping change, not up to sampling noise (measured: without this the
// first 2000 draws were 0.10–0.14 SD off in mean). Too few rows to whiten: centred only.
MatrixXd momentMatchedDraws(uint64_t seed, const std::string& sex, uint64_t stream,
                            std::size_t count, Eigen::Index dims) {
  MatrixXd z(static_cast<Eigen::Index>(count), dims);
  for (std::size_t i = 0; i < count; ++i) {
    Rng rng(candidateSeed(seed, sex, stream, i));
    for (Eigen::Index a = 0; a < dims; ++a) z(static_cast<Eigen::Index>(i), a) = rng.normal();
  }
  if (count < 2) return z;
  z.rowwise() -= z.colwise().mean();
  if (static_cast<Eigen::Index>(count) <= 2 * dims) return z;
  const MatrixXd s = z.transpose() * z / static_cast<double>(count - 1);
  const Eigen::LLT<MatrixXd> llt(s);
  if (llt.info() != Eigen::Success) return z;
  // z·L⁻ᵀ has covariance L⁻¹ S L⁻ᵀ = I.
  return llt.matrixL().solve(z.transpose()).transpose();
}

struct Candidate {
  PopulationBody body;
  VectorXd features;    // standardised draw (measurements, age) and 1
  bool fitted = false;  // accepted fit
  bool intersects = false;
  SelfIntersectionReport report;
  double checkSeconds = 0;
};

}  // namespace

std::vector<SliderSpec> freeSliders(const std::string& sex) {
  std::vector<SliderSpec> s = {
      {"age", kAgeSliderMin, kAgeSliderMax, 0.5, kAgePriorScale},
      {"muscle", 0, 1, 0.5},
      {"weight", 0, 1, 0.5},
      {"height", 0, 1, 0.5},
      {"proportions", 0, 1, 0.5},
  };
  // Breast size ≤ 0.7: at 1 (where 60 % of the fits went) the breasts' underside pushed into the
  // torso in 73 % of the women (triangle pairs under the bust); at ≤ 0.7, with measure-bust
  // ≤ 0.5 and torso-muscle-dorsi ≤ 0.5 (folds behind the armpit), 13 %, at 2 % failed fits.
  if (sex == "female") s.push_back({"breastsize", 0, 0.7, 0.5});
  // The 20 measure-* modifiers; waist-to-hip near −1 draws a belt-like groove (docs/population.md
  // §3, pitfall 5).
  for (const char* m :
       {"measure-neckcirc",       "measure-neckheight",     "measure-upperarm",
        "measure-upperarmlenght", "measure-lowerarmlenght", "measure-wrist",
        "measure-frontchest",     "measure-bust",           "measure-underbust",
        "measure-waist",          "measure-napetowaist",    "measure-waisttohip",
        "measure-shoulder",       "measure-hips",           "measure-upperlegheight",
        "measure-thighcirc",      "measure-lowerlegheight", "measure-calf",
        "measure-kneecirc",       "measure-ankle"}) {
    const bool waistToHip = std::string(m) == "measure-waisttohip";
    const bool bust = std::string(m) == "measure-bust";
    s.push_back({m, waistToHip ? -0.5 : -1.0, waistToHip || bust ? 0.5 : 1.0, 0});
  }
  // docs/population.md §4's shape sliders, plus (measured, not in the prototype's list) the
  // vertical scales of torso, hips and neck, the hip height, the back and chest muscles and the
  // shoulder muscle: this catalogue fits 20 measurements, not 12, and without them 11 % of female
  // fits stayed above 0.05 SD (cervicale / crotch heights, crotch length and shoulder girth held by
  // bounds); with them 2 %.
  for (const char* m :
       {"torso-scale-depth", "torso-scale-horiz", "torso-vshape", "hip-scale-depth",
        "hip-scale-horiz", "stomach-pregnant", "buttocks-volume", "upperleg", "lowerleg",
        "stomach-navel-in-out", "stomach-navel-down-up", "hip-waist", "torso-scale-vert",
        "hip-scale-vert", "neck-scale-vert", "hip-trans-down-up", "torso-muscle-dorsi",
        "torso-muscle-pectoral", "upperarm-shoulder-muscle"})
    s.push_back({m, -1, std::string(m) == "torso-muscle-dorsi" ? 0.5 : 1.0, 0});
  // The head's size and fat ("head" is MakeHuman's head-skinny|fat): head circumference.
  for (const char* m : {"head-scale-horiz", "head-scale-depth", "head"}) s.push_back({m, -1, 1, 0});
  return s;
}

SliderValues fixedSliders(const std::string& sex) {
  return {{"gender", sex == "male" ? 1.0 : 0.0}};
}

SliderValues bodySliders(const Population& population, std::size_t i) {
  SliderValues values = population.fixed;
  const PopulationBody& b = population.bodies[i];
  for (std::size_t k = 0; k < population.sliders.size(); ++k)
    values[population.sliders[k].name] = b.sliders[k];
  return values;
}

namespace {

// ---------------------------------------------------------------- buildPopulation, step by step

Status checkOptions(const PopulationOptions& options) {
  if (options.n == 0 || options.threads < 1 || !(options.priorWeight >= 0) ||
      !(options.acceptSd > 0) || options.restarts < 0 || options.maxIterations < 1 ||
      options.redraws < 0 || options.redraws > static_cast<int>(std::size(kRedrawAlpha)))
    return Status(ErrorCode::kInvalidArgument,
                  "population: n, threads and maxIterations must be ≥ 1, restarts ≥ 0, "
                  "redraws in [0, 3], priorWeight ≥ 0, acceptSd > 0");
  return Status::ok();
}

// One population's build: the set-up its steps share, then the pilot, the candidates and the
// tally (buildPopulation lists them in order).
class Builder {
 public:
  Builder(const BodyBasis& basis, const Measurer& measurer, const AnsurStats& stats,
          const PopulationOptions& options, const BodyJacobian& jac,
          const SelfIntersectionChecker& checker)
      : basis_(basis),
        measurer_(measurer),
        stats_(stats),
        options_(options),
        jac_(jac),
        checker_(checker) {}

  Status chooseSliders();
  Status chooseMeasurements();
  Status makeFitContexts();
  // The pilot: shape-only fits from the prior. They calibrate the density (kFit) and give the
  // warm start of every population fit.
  Status runPilot();
  Status runCandidates();
  Population finish();

 private:
  Targets makeTargets(bool withMass, double density) const;
  VectorXd standardNormalDraw(Candidate& c, uint64_t stream, std::size_t index, int redraw,
                              Rng& rng) const;
  void attempt(const FitContext& fc, const Targets& targets, const VectorXd& target,
               const VectorXd& prior, bool withMass, double density, Rng& rng, Candidate& c) const;
  Candidate runCandidate(uint64_t stream, std::size_t index, int redraw, const Targets& targets,
                         bool withMass, double density) const;
  std::vector<Candidate> runBatch(uint64_t stream, std::size_t begin, std::size_t end,
                                  const Targets& targets, bool withMass, double density,
                                  int redraws);
  DensityCalibration calibrate(const std::vector<const Candidate*>& bodies) const;
  void warmStart(const std::vector<const Candidate*>& pilotOk);
  void tally();

  const BodyBasis& basis_;
  const Measurer& measurer_;
  const AnsurStats& stats_;
  const PopulationOptions& options_;
  const BodyJacobian& jac_;
  const SelfIntersectionChecker& checker_;
  Population pop_;
  // Sampled variables: every ANSUR measurement the measurer has, then age.
  std::vector<int> sampled_;  // indices into stats
  std::vector<int> measurerIndex_;
  int bodyMass_ = -1;
  std::vector<bool> fitted_;
  Eigen::Index dims_ = 0;
  MatrixXd cov_, L_;
  VectorXd mu_;
  double massDefinitionDensity_ = 0;
  FitContext ctx_, tight_;
  Eigen::Index n_ = 0;  // free sliders
  MatrixXd pilotDraws_, populationDraws_;
  std::mutex progressMutex_;
  std::size_t done_ = 0, total_ = 0;
  // After the pilot: the density and the targets of the population fits.
  std::vector<Candidate> pilot_;
  double density_ = 0;
  bool withMass_ = false;
  Targets shapeTargets_, targets_;
  std::vector<Candidate> all_;  // every candidate run, in (index, redraw) order
};

Status Builder::chooseSliders() {
  pop_.sex = stats_.sex;
  pop_.seed = options_.seed;
  pop_.options = options_;
  pop_.options.progress = nullptr;
  pop_.sliders = freeSliders(stats_.sex);
  for (const std::string& extra : options_.extraSliders) pop_.sliders.push_back({extra, -1, 1, 0});
  for (SliderSpec& spec : pop_.sliders) {
    auto it = options_.boundOverrides.find(spec.name);
    if (it == options_.boundOverrides.end()) continue;
    if (!(it->second.first < it->second.second))
      return Status(ErrorCode::kInvalidArgument,
                    "population: empty bounds for '" + spec.name + "'");
    spec.lo = it->second.first;
    spec.hi = it->second.second;
    spec.prior = std::clamp(spec.prior, spec.lo, spec.hi);
  }
  pop_.fixed = fixedSliders(stats_.sex);
  return Status::ok();
}

Status Builder::chooseMeasurements() {
  for (std::size_t i = 0; i < stats_.names.size(); ++i) {
    if (stats_.names[i] == "age") continue;
    const int m = measurer_.indexOf(stats_.names[i]);
    if (m < 0)
      return Status(
          ErrorCode::kInvalidArgument,
          "population: the measurement definitions lack ANSUR's '" + stats_.names[i] + "'");
    if (stats_.names[i] == "body_mass") bodyMass_ = static_cast<int>(pop_.measurementNames.size());
    sampled_.push_back(static_cast<int>(i));
    measurerIndex_.push_back(m);
    pop_.measurementNames.push_back(stats_.names[i]);
  }
  fitted_.assign(pop_.measurementNames.size(), true);
  for (const std::string& name : options_.unfitted) {
    auto it = std::find(pop_.measurementNames.begin(), pop_.measurementNames.end(), name);
    if (it == pop_.measurementNames.end())
      return Status(ErrorCode::kInvalidArgument,
                    "population: cannot leave out '" + name + "': not an ANSUR measurement");
    fitted_[it - pop_.measurementNames.begin()] = false;
  }
  const int ageIndex = stats_.indexOf("age");
  if (bodyMass_ < 0 || ageIndex < 0)
    return Status(ErrorCode::kInvalidArgument, "population: ANSUR statistics lack body_mass / age");
  sampled_.push_back(ageIndex);
  dims_ = static_cast<Eigen::Index>(sampled_.size());
  cov_.resize(dims_, dims_);
  mu_.resize(dims_);
  for (Eigen::Index a = 0; a < dims_; ++a) {
    mu_[a] = stats_.mean[sampled_[a]];
    for (Eigen::Index b = 0; b < dims_; ++b)
      cov_(a, b) = stats_.covariance(sampled_[a], sampled_[b]);
  }
  Eigen::LLT<MatrixXd> llt(cov_);
  if (llt.info() != Eigen::Success)
    return Status(ErrorCode::kInvalidArgument,
                  "population: the ANSUR covariance is not positive "
                  "definite");
  L_ = llt.matrixL();
  massDefinitionDensity_ =
      measurer_.definitions().measurements[measurerIndex_[bodyMass_]].densityKgPerM3;
  return Status::ok();
}

Status Builder::makeFitContexts() {
  ctx_.jac = &jac_;
  ctx_.measurer = &measurer_;
  BODYFIT_ASSIGN_OR_RETURN(ctx_.base, jac_.sliderVector(pop_.fixed));
  ctx_.specs = pop_.sliders;
  ctx_.options = &options_;
  n_ = static_cast<Eigen::Index>(pop_.sliders.size());
  ctx_.lo.resize(n_);
  ctx_.priorWeight.resize(n_);
  ctx_.hi.resize(n_);
  for (Eigen::Index k = 0; k < n_; ++k) {
    const int j = jac_.sliderIndex(pop_.sliders[k].name);
    if (j < 0)
      return Status(ErrorCode::kInvalidArgument,
                    "population: the basis has no slider '" + pop_.sliders[k].name + "'");
    ctx_.free.push_back(static_cast<uint32_t>(j));
    ctx_.kinks.push_back(jac_.kinks(static_cast<uint32_t>(j)));
    ctx_.priorWeight[k] = options_.priorWeight * pop_.sliders[k].priorScale;
    ctx_.lo[k] = pop_.sliders[k].lo;
    ctx_.hi[k] = pop_.sliders[k].hi;
  }
  // The retry context for self-intersecting bodies: modifier ranges shrunk towards their priors
  // by options.tighterRetry (macros keep theirs).
  tight_ = ctx_;
  for (Eigen::Index k = 0; k < n_; ++k) {
    const std::string& name = pop_.sliders[k].name;
    if (name == "age" || name == "muscle" || name == "weight" || name == "height" ||
        name == "proportions")
      continue;
    const double prior = std::clamp(pop_.sliders[k].prior, ctx_.lo[k], ctx_.hi[k]);
    tight_.lo[k] = prior + options_.tighterRetry * (ctx_.lo[k] - prior);
    tight_.hi[k] = prior + options_.tighterRetry * (ctx_.hi[k] - prior);
  }
  pilotDraws_ = momentMatchedDraws(options_.seed, stats_.sex, kPilotStream, options_.pilot, dims_);
  populationDraws_ =
      momentMatchedDraws(options_.seed, stats_.sex, kPopulationStream, options_.n, dims_);
  return Status::ok();
}

Targets Builder::makeTargets(bool withMass, double density) const {
  Targets t;
  for (std::size_t i = 0; i < measurerIndex_.size(); ++i) {
    const bool mass = static_cast<int>(i) == bodyMass_;
    if ((mass && !withMass) || !fitted_[i]) continue;
    t.measurerIndex.push_back(measurerIndex_[i]);
    t.sd.push_back(stats_.sd[sampled_[i]]);
    t.scale.push_back(mass ? density / massDefinitionDensity_ : 1.0);
  }
  return t;
}

// The candidate's standard-normal draw: its moment-matched row, blended with a fresh draw for a
// redraw (which also gets its own seed and `rng`).
VectorXd Builder::standardNormalDraw(Candidate& c, uint64_t stream, std::size_t index, int redraw,
                                     Rng& rng) const {
  VectorXd z(dims_);
  // Drawn even when the moment-matched row replaces it: the restarts then see the same rng
  // stream either way.
  for (Eigen::Index a = 0; a < dims_; ++a) z[a] = rng.normal();
  const MatrixXd& matched = stream == kPilotStream ? pilotDraws_ : populationDraws_;
  if (static_cast<Eigen::Index>(index) < matched.rows())
    z = matched.row(static_cast<Eigen::Index>(index)).transpose();
  if (redraw > 0) {
    const double alpha = kRedrawAlpha[redraw - 1];
    c.body.seed = candidateSeed(options_.seed, stats_.sex,
                                stream + kRedrawStreamStep * static_cast<uint64_t>(redraw), index);
    rng = Rng(c.body.seed);
    for (Eigen::Index a = 0; a < dims_; ++a)
      z[a] = std::sqrt(1 - alpha * alpha) * z[a] + alpha * rng.normal();
  }
  return z;
}

// One attempt within `fc`'s bounds: fit, rebuild from the rounded sliders, measure, check.
void Builder::attempt(const FitContext& fc, const Targets& targets, const VectorXd& target,
                      const VectorXd& prior, bool withMass, double density, Rng& rng,
                      Candidate& c) const {
  const FitOutcome fit = fitOne(fc, targets, target, prior, c.features, rng);
  const int iterations = c.body.fit.iterations, evaluations = c.body.fit.evaluations;
  const double seconds = c.body.fit.seconds;
  c.body.fit = fit.stats;
  c.body.fit.iterations += iterations;
  c.body.fit.evaluations += evaluations;
  c.body.fit.seconds += seconds;
  c.fitted = c.intersects = false;
  c.report = SelfIntersectionReport();
  if (!fit.ok) return;
  c.body.sliders.resize(n_);
  for (Eigen::Index k = 0; k < n_; ++k)
    c.body.sliders[k] = std::clamp(roundTo(fit.theta[k], 1e-6), fc.lo[k], fc.hi[k]);
  // The stored body: what basis.build() gives for the stored (rounded) sliders.
  SliderValues values = pop_.fixed;
  for (Eigen::Index k = 0; k < n_; ++k) values[pop_.sliders[k].name] = c.body.sliders[k];
  auto mesh = basis_.build(values);
  if (!mesh.isOk()) return;
  auto measured = measurer_.measure(mesh.value());
  if (!measured.isOk()) return;
  c.body.achieved.resize(measurerIndex_.size());
  double worst = 0;
  for (std::size_t i = 0; i < measurerIndex_.size(); ++i) {
    const bool mass = static_cast<int>(i) == bodyMass_;
    const double v =
        measured.value()[measurerIndex_[i]] * (mass ? density / massDefinitionDensity_ : 1.0);
    c.body.achieved[i] = roundTo(v, mass ? 0.001 : 0.01);
    if ((!mass || withMass) && fitted_[i])
      worst = std::max(worst, std::abs(v - c.body.target[i]) / stats_.sd[sampled_[i]]);
  }
  c.body.fit.maxResidualSd = worst;
  c.fitted = worst < options_.acceptSd;
  if (c.fitted && options_.checkIntersections) {
    const Stopwatch watch;
    c.report = checker_.check(mesh.value());
    c.checkSeconds += watch.seconds();
    c.intersects = c.report.sameSidePairs + c.report.armInside > 0 ||
                   c.report.midlineDepthMm > options_.contactDepthMm ||
                   (options_.dropFlipped && c.report.flipped > 0);
  }
}

// One candidate: draw, fit, rebuild from rounded sliders, measure, check.
Candidate Builder::runCandidate(uint64_t stream, std::size_t index, int redraw,
                                const Targets& targets, bool withMass, double density) const {
  Candidate c;
  c.body.index = static_cast<uint32_t>(index);
  c.body.redraw = redraw;
  c.body.seed = candidateSeed(options_.seed, stats_.sex, stream, index);
  Rng rng(c.body.seed);
  const VectorXd z = standardNormalDraw(c, stream, index, redraw, rng);
  const Eigen::Index dims = dims_;
  const VectorXd x = mu_ + L_ * z;
  c.body.target.assign(x.data(), x.data() + dims - 1);
  for (double& v : c.body.target) v = roundTo(v, 0.01);
  c.body.target[bodyMass_] = roundTo(x[bodyMass_], 0.001);
  c.body.ageYears = roundTo(x[dims - 1], 0.01);
  VectorXd target(static_cast<Eigen::Index>(targets.measurerIndex.size()));
  for (Eigen::Index i = 0, k = 0; i < dims - 1; ++i)
    if ((withMass || i != bodyMass_) && fitted_[i]) target[k++] = c.body.target[i];
  VectorXd prior(n_);
  for (Eigen::Index k = 0; k < n_; ++k) prior[k] = pop_.sliders[k].prior;
  prior[0] = ageSlider(c.body.ageYears);  // freeSliders() starts with age
  c.features.resize(dims + 1);
  for (Eigen::Index a = 0; a < dims; ++a) c.features[a] = (x[a] - mu_[a]) / std::sqrt(cov_(a, a));
  c.features[dims] = 1;
  attempt(ctx_, targets, target, prior, withMass, density, rng, c);
  // Self-intersecting: once more with every modifier's range shrunk towards its prior
  // (docs/population.md §3, pitfall 6: prefer tighter bounds over rejecting, which biases the
  // tails; measured, the dropped women were the small ones: mass −0.9 SD, thigh girth −1.05 SD).
  if (c.intersects && options_.tighterRetry > 0 && options_.tighterRetry < 1) {
    attempt(tight_, targets, target, prior, withMass, density, rng, c);
    c.body.fit.tightened = true;
  }
  return c;
}

// Candidates begin..end, each followed by up to `redraws` replacements while it is dropped;
// returned in (index, redraw) order.
std::vector<Candidate> Builder::runBatch(uint64_t stream, std::size_t begin, std::size_t end,
                                         const Targets& targets, bool withMass, double density,
                                         int redraws) {
  std::vector<std::vector<Candidate>> out(end - begin);
  total_ += end - begin;
  parallelFor(begin, end, options_.threads, [&](std::size_t i) {
    for (int r = 0; r <= redraws; ++r) {
      out[i - begin].push_back(runCandidate(stream, i, r, targets, withMass, density));
      const Candidate& c = out[i - begin].back();
      if (c.fitted && !c.intersects) break;
    }
    if (options_.progress) {
      std::lock_guard<std::mutex> lock(progressMutex_);
      options_.progress(++done_, total_);
    }
  });
  std::vector<Candidate> flat;
  for (std::vector<Candidate>& attempts : out)
    for (Candidate& c : attempts) flat.push_back(std::move(c));
  return flat;
}

// Density: ρ = Σ V m / Σ V² over shape-only fits (pilot, or the population itself).
DensityCalibration Builder::calibrate(const std::vector<const Candidate*>& bodies) const {
  const int bodyMass = bodyMass_;
  DensityCalibration d;
  double vm = 0, vv = 0;
  for (const Candidate* c : bodies) {
    // achieved body_mass is at the density the candidate was run with (1000 for shape-only).
    const double volume = c->body.achieved[bodyMass] / massDefinitionDensity_;  // m³
    vm += volume * c->body.target[bodyMass];
    vv += volume * volume;
  }
  d.bodies = bodies.size();
  if (vv <= 0) return d;
  d.densityKgPerM3 = vm / vv;
  double sum = 0, sum2 = 0;
  for (const Candidate* c : bodies) {
    const double e = d.densityKgPerM3 * c->body.achieved[bodyMass] / massDefinitionDensity_ -
                     c->body.target[bodyMass];
    sum += e;
    sum2 += e * e;
    d.maxAbsResidualKg = std::max(d.maxAbsResidualKg, std::abs(e));
  }
  const double k = static_cast<double>(bodies.size());
  d.meanResidualKg = sum / k;
  d.sdResidualKg = k > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / k) / (k - 1))) : 0;
  return d;
}

// The warm start: a ridge regression of the pilot's sliders on its standardised draws.
void Builder::warmStart(const std::vector<const Candidate*>& pilotOk) {
  const auto features = dims_ + 1;
  if (pilotOk.size() < 2 * static_cast<std::size_t>(features)) return;
  MatrixXd F(static_cast<Eigen::Index>(pilotOk.size()), features);
  MatrixXd T(static_cast<Eigen::Index>(pilotOk.size()), n_);
  for (std::size_t i = 0; i < pilotOk.size(); ++i) {
    F.row(static_cast<Eigen::Index>(i)) = pilotOk[i]->features.transpose();
    for (Eigen::Index k = 0; k < n_; ++k)
      T(static_cast<Eigen::Index>(i), k) = pilotOk[i]->body.sliders[k];
  }
  MatrixXd A = F.transpose() * F;
  A.diagonal().head(dims_).array() += 1.0;  // ridge on the standardised features, not the 1
  ctx_.warm = A.ldlt().solve(F.transpose() * T);
  tight_.warm = ctx_.warm;
}

Status Builder::runPilot() {
  shapeTargets_ = makeTargets(false, massDefinitionDensity_);
  density_ = massDefinitionDensity_;
  std::vector<const Candidate*> pilotOk;
  if (options_.pilot > 0) {
    pilot_ =
        runBatch(kPilotStream, 0, options_.pilot, shapeTargets_, false, massDefinitionDensity_, 0);
    for (const Candidate& c : pilot_)
      if (c.fitted && !c.intersects) pilotOk.push_back(&c);
  }
  warmStart(pilotOk);
  if (options_.mass == MassMode::kFit) {
    pop_.density = calibrate(pilotOk);
    if (!(pop_.density.densityKgPerM3 > 0))
      return Status(ErrorCode::kOptimizationFailed, "population: no pilot body could be fitted");
    density_ = pop_.density.densityKgPerM3;
  }
  withMass_ = options_.mass == MassMode::kFit;
  targets_ = withMass_ ? makeTargets(true, density_) : shapeTargets_;
  return Status::ok();
}

// Candidates until n are kept; each batch sized by the failure rate so far.
Status Builder::runCandidates() {
  const std::size_t n = options_.n;
  std::size_t kept = 0, begin = 0;
  while (kept < n) {
    if (begin >= 3 * n)
      return Status(ErrorCode::kOptimizationFailed, "population: only " + std::to_string(kept) +
                                                        " of " + std::to_string(begin) +
                                                        " candidates could be fitted without "
                                                        "self-intersections");
    const double rate = begin == 0 ? 1.0 : std::max(0.05, static_cast<double>(kept) / begin);
    const std::size_t want = n - kept;
    const std::size_t batch = std::min<std::size_t>(
        3 * n - begin, begin == 0
                           ? n
                           : std::max<std::size_t>(static_cast<std::size_t>(want / rate * 1.1) + 1,
                                                   static_cast<std::size_t>(2 * options_.threads)));
    std::vector<Candidate> more = runBatch(kPopulationStream, begin, begin + batch, targets_,
                                           withMass_, density_, options_.redraws);
    begin += batch;
    for (Candidate& c : more) {
      kept += c.fitted && !c.intersects;
      all_.push_back(std::move(c));
    }
  }
  return Status::ok();
}

// The first n kept by index: independent of batch sizes and threads; every fitted candidate's
// checks are counted, dropped or not.
void Builder::tally() {
  for (const Candidate& c : all_) {
    if (pop_.bodies.size() == options_.n) break;
    ++pop_.candidates;
    pop_.fitSeconds += c.body.fit.seconds;
    pop_.checkSeconds += c.checkSeconds;
    pop_.tightened += c.body.fit.tightened;
    if (!c.fitted) {
      ++pop_.failedFits;
      pop_.failedResidualsSd.push_back(c.body.fit.maxResidualSd);
      continue;
    }
    pop_.flippedBodies += c.report.flipped > 0;
    pop_.midlineBodies += c.report.midline > 0;
    pop_.armInsideBodies += c.report.armInside > 0;
    pop_.intersectingBodies += c.report.intersecting > 0;
    pop_.sameSideBodies += c.report.sameSidePairs > 0;
    pop_.cleftOnlyBodies += c.report.cleftPairs > 0 && c.report.sameSidePairs == 0;
    if (c.report.midline > 0) pop_.midlineDepthsMm.push_back(c.report.midlineDepthMm);
    if (c.intersects) {
      ++pop_.selfIntersecting;
      continue;
    }
    pop_.keptWithFlips += c.report.flipped > 0;
    pop_.keptTightened += c.body.fit.tightened;
    pop_.keptRedraws += c.body.redraw > 0;
    pop_.bodies.push_back(c.body);
  }
}

// The tally, and for shape-only fits the density calibrated on the kept bodies themselves.
Population Builder::finish() {
  tally();
  if (!withMass_) {
    std::vector<const Candidate*> ok;
    for (const Candidate& c : all_)
      if (c.fitted && !c.intersects && ok.size() < options_.n) ok.push_back(&c);
    pop_.density = calibrate(ok);
    for (PopulationBody& b : pop_.bodies)
      b.achieved[bodyMass_] = roundTo(
          b.achieved[bodyMass_] * pop_.density.densityKgPerM3 / massDefinitionDensity_, 0.001);
  }
  return std::move(pop_);
}

}  // namespace

Result<Population> buildPopulation(const BodyBasis& basis, const Measurer& measurer,
                                   const AnsurStats& stats, const PopulationOptions& options) {
  const Stopwatch watch;
  BODYFIT_RETURN_IF_ERROR(checkOptions(options));
  BODYFIT_ASSIGN_OR_RETURN(BodyJacobian jac, BodyJacobian::create(basis));
  BODYFIT_ASSIGN_OR_RETURN(
      SelfIntersectionChecker checker,
      SelfIntersectionChecker::create(basis.templateMesh(), measurer.definitions()));
  Builder builder(basis, measurer, stats, options, jac, checker);
  BODYFIT_RETURN_IF_ERROR(builder.chooseSliders());
  BODYFIT_RETURN_IF_ERROR(builder.chooseMeasurements());
  BODYFIT_RETURN_IF_ERROR(builder.makeFitContexts());
  BODYFIT_RETURN_IF_ERROR(builder.runPilot());
  BODYFIT_RETURN_IF_ERROR(builder.runCandidates());
  Population pop = builder.finish();
  pop.totalSeconds = watch.seconds();
  return pop;
}

std::string toJson(const Population& p) {
  ordered_json head;
  head["format"] = "bodyfit-population";
  head["version"] = 1;
  head["sex"] = p.sex;
  head["seed"] = p.seed;
  head["n"] = p.bodies.size();
  head["source"] =
      "MakeHuman body basis (CC0) fitted to measurement vectors drawn from the ANSUR II "
      "statistics (data/ansur2_stats.json; public domain)";
  head["rebuild"] =
      "basis.build(fixed + {sliders[k]: body.sliders[k]}); every other slider keeps its default";
  head["fit"] = {
      {"solver", p.options.solver == Solver::kLevenbergMarquardt ? "bounded Levenberg-Marquardt"
                                                                 : "L-BFGS-B"},
      {"mass", p.options.mass == MassMode::kFit ? "fitted at the calibrated density"
                                                : "calibrated density only"},
      {"prior_weight", p.options.priorWeight},
      {"accept_max_residual_sd", p.options.acceptSd},
      {"restarts", p.options.restarts},
      {"max_iterations", p.options.maxIterations},
      {"pilot", p.options.mass == MassMode::kFit ? p.options.pilot : 0},
      {"self_intersection_check", p.options.checkIntersections}};
  head["density_kg_m3"] = roundTo(p.density.densityKgPerM3, 0.01);
  head["density_calibration"] = {
      {"bodies", p.density.bodies},
      {"mean_residual_kg", roundTo(p.density.meanResidualKg, 0.001)},
      {"sd_residual_kg", roundTo(p.density.sdResidualKg, 0.001)},
      {"max_abs_residual_kg", roundTo(p.density.maxAbsResidualKg, 0.001)}};
  head["counts"] = {{"candidates", p.candidates},
                    {"failed_fits", p.failedFits},
                    {"self_intersecting", p.selfIntersecting},
                    {"kept", p.bodies.size()}};
  ordered_json fixed = ordered_json::object();
  for (const auto& [name, v] : p.fixed) fixed[name] = v;
  head["fixed"] = fixed;
  ordered_json sliders = ordered_json::array();
  for (const SliderSpec& s : p.sliders)
    sliders.push_back({{"name", s.name}, {"min", s.lo}, {"max", s.hi}});
  head["sliders"] = sliders;
  head["measurements"] = p.measurementNames;
  head["units"] = "mm; body_mass kg; age years";
  std::string text = head.dump(1);
  text.erase(text.find_last_of('}'));  // reopen the object to append the bodies
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  text += ",\n \"bodies\": [\n";
  for (std::size_t i = 0; i < p.bodies.size(); ++i) {
    const PopulationBody& b = p.bodies[i];
    ordered_json j;
    char id[32];
    std::snprintf(id, sizeof id, "%s-%05u", p.sex.c_str(), b.index);
    j["id"] = id;
    j["seed"] = b.seed;
    j["redraw"] = b.redraw;
    j["age"] = b.ageYears;
    j["sliders"] = b.sliders;
    j["target"] = b.target;
    j["achieved"] = b.achieved;
    text += "  " + j.dump() + (i + 1 < p.bodies.size() ? ",\n" : "\n");
  }
  text += " ]\n}\n";
  return text;
}

}  // namespace bodyfit::population
