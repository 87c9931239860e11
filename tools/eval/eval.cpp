// `bodyfit eval` (eval.h): held-out population bodies, ANSUR II subjects, few inputs against a
// least-squares floor, per-stage timing; a Markdown and a JSON report.
#include "eval/eval.h"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "ansur/ansur_stats.h"
#include "bodyfit/estimate.h"
#include "io/file_io.h"
#include "population/population.h"
#include "population/self_intersection.h"

namespace bodyfit::eval {
using nlohmann::ordered_json;

namespace {

constexpr int kStages = 3;  // linear, pca (stage 1), full (stage 2)
const char* const kStageNames[kStages] = {"linear", "pca", "full"};
const char* const kStageTitles[kStages] = {"linear", "stage 1", "stage 2"};
const double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<std::string> kFewTwo = {"stature", "body_mass"};
const std::vector<std::string> kFewFive = {"stature", "body_mass", "chest_circumference",
                                           "waist_circumference", "hip_circumference"};

// One estimate to run, with what is known about the truth.
struct Case {
  std::string id;
  MeasurementValues given;
  std::vector<double> truth;  // model order; NaN where unknown
  const Mesh* trueBody = nullptr;
};

struct CaseResult {
  bool ok = false;
  std::string error;
  std::vector<std::vector<double>> values;  // per stage run, model order
  std::vector<double> vertexErrorMm;        // per stage run (true body known)
  std::map<std::string, Prediction> predicted;
  StageTiming timings;
  bool converged = false;
  std::size_t warnings = 0;
  RefineStop stop = RefineStop::kConverged;
  DisplacementStats displacement;
  bool finite = true;
  double linearR = 0, pcaR = 0;  // Mahalanobis distances of the PCA weights
  // Self-intersection checks of the linear and the final body (−1: not checked).
  long startPairs = -1, endPairs = -1, startArmInside = -1, endArmInside = -1;
  double startMidlineMm = 0, endMidlineMm = 0;
};

void parallelFor(std::size_t n, int threads, const std::function<void(std::size_t)>& fn) {
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < n; i = next++) fn(i);
  };
  const int t = std::max(1, std::min<int>(threads, static_cast<int>(n)));
  std::vector<std::thread> pool;
  for (int k = 1; k < t; ++k) pool.emplace_back(worker);
  worker();
  for (std::thread& th : pool) th.join();
}

double meanVertexDistance(const Mesh& a, const Mesh& b) {
  const std::size_t n = a.vertexCount();
  double sum = 0;
  for (std::size_t v = 0; v < n; ++v) {
    const double dx = a.positions[3 * v] - b.positions[3 * v];
    const double dy = a.positions[3 * v + 1] - b.positions[3 * v + 1];
    const double dz = a.positions[3 * v + 2] - b.positions[3 * v + 2];
    sum += std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return n ? sum / static_cast<double>(n) : 0;
}

bool allFinite(const Mesh& m) {
  for (float p : m.positions)
    if (!std::isfinite(p)) return false;
  return true;
}

std::vector<CaseResult> runCases(const Estimator& estimator,
                                 const population::SelfIntersectionChecker* checker,
                                 const std::vector<Case>& cases, EstimateStages stages, int threads,
                                 const EstimateOptions& base, const fit::Tuning& tuning) {
  std::vector<CaseResult> out(cases.size());
  EstimateOptions options = base;
  options.stages = stages;
  options.keepStages = true;
  parallelFor(cases.size(), threads, [&](std::size_t i) {
    const Case& c = cases[i];
    CaseResult& r = out[i];
    auto e = estimator.estimate(c.given, options, tuning);
    if (!e.isOk()) {
      r.error = e.status().toString();
      return;
    }
    const Estimate& est = e.value();
    r.ok = true;
    for (const StageBody& s : est.stageBodies) {
      r.values.push_back(s.values);
      r.finite = r.finite && allFinite(s.mesh);
      if (c.trueBody) r.vertexErrorMm.push_back(meanVertexDistance(s.mesh, *c.trueBody));
    }
    r.predicted = est.predicted;
    r.timings = est.timings;
    r.converged = est.converged;
    r.warnings = est.warnings.size();
    r.stop = est.refineStop;
    r.linearR = est.linearMahalanobis;
    r.pcaR = est.pcaMahalanobis;
    r.displacement = est.refineDisplacement;
    if (checker && !est.stageBodies.empty()) {
      const population::SelfIntersectionReport a = checker->check(est.stageBodies.front().mesh);
      const population::SelfIntersectionReport b = checker->check(est.stageBodies.back().mesh);
      r.startPairs = static_cast<long>(a.intersecting);
      r.endPairs = static_cast<long>(b.intersecting);
      r.startArmInside = static_cast<long>(a.armInside);
      r.endArmInside = static_cast<long>(b.armInside);
      r.startMidlineMm = a.midlineDepthMm;
      r.endMidlineMm = b.midlineDepthMm;
    }
  });
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

std::string fmt(double v, int digits = 2) {
  if (!std::isfinite(v)) return "–";
  std::ostringstream s;
  s.precision(digits);
  s << std::fixed << v;
  return s.str();
}

// JSON numbers: rounded so the report is stable to read and diff; NaN becomes null.
ordered_json num(double v, double quantum = 1e-4) {
  if (!std::isfinite(v)) return nullptr;
  return std::round(v / quantum) * quantum;
}

// |achieved − requested| per measurement and stage, over the cases that gave it.
struct FidelityRow {
  std::string name;
  double allowance = 0;
  std::size_t n = 0;
  double meanAbs[kStages] = {kNaN, kNaN, kNaN}, maxAbs[kStages] = {kNaN, kNaN, kNaN};
  std::size_t within[kStages] = {0, 0, 0};
};
struct Fidelity {
  std::vector<FidelityRow> rows;
  int stages = 0;
  std::size_t pairs = 0, cases = 0, failed = 0;
  double meanAbs[kStages] = {kNaN, kNaN, kNaN};  // over every length pair (mm; body_mass out)
  double maxAbs[kStages] = {kNaN, kNaN, kNaN};
  double massMeanAbs[kStages] = {kNaN, kNaN, kNaN};
  std::size_t within[kStages] = {0, 0, 0};  // every pair, body_mass included
  std::size_t converged = 0;
};

Fidelity fidelity(const ShapeModel& model, const std::vector<Case>& cases,
                  const std::vector<CaseResult>& results) {
  Fidelity f;
  const std::vector<std::string> names = model.measurementNames();
  const auto& defs = model.definitions().measurements;
  f.stages = 0;
  for (const CaseResult& r : results)
    if (r.ok) f.stages = std::max(f.stages, static_cast<int>(r.values.size()));
  std::vector<std::vector<double>> lenErr(kStages), massErr(kStages);
  for (std::size_t i = 0; i < names.size(); ++i) {
    FidelityRow row;
    row.name = names[i];
    row.allowance = defs[i].allowanceMm;
    std::vector<std::vector<double>> err(kStages);
    for (std::size_t c = 0; c < cases.size(); ++c) {
      auto it = cases[c].given.find(names[i]);
      if (it == cases[c].given.end() || !results[c].ok) continue;
      ++row.n;
      for (int s = 0; s < f.stages && s < static_cast<int>(results[c].values.size()); ++s) {
        const std::vector<double>& v = results[c].values[s];
        const double e = v.size() > i ? std::abs(v[i] - it->second) : kNaN;
        err[s].push_back(e);
        if (e <= row.allowance) ++row.within[s];
        (names[i] == "body_mass" ? massErr : lenErr)[s].push_back(e);
      }
    }
    if (!row.n) continue;
    for (int s = 0; s < f.stages; ++s) {
      row.meanAbs[s] = mean(err[s]);
      row.maxAbs[s] = err[s].empty() ? kNaN : *std::max_element(err[s].begin(), err[s].end());
      f.within[s] += row.within[s];
    }
    f.pairs += row.n;
    f.rows.push_back(row);
  }
  for (int s = 0; s < f.stages; ++s) {
    f.meanAbs[s] = mean(lenErr[s]);
    f.maxAbs[s] = lenErr[s].empty() ? kNaN : *std::max_element(lenErr[s].begin(), lenErr[s].end());
    f.massMeanAbs[s] = mean(massErr[s]);
  }
  f.cases = cases.size();
  for (const CaseResult& r : results) {
    if (!r.ok) ++f.failed;
    if (r.ok && r.converged) ++f.converged;
  }
  return f;
}

ordered_json fidelityJson(const Fidelity& f) {
  ordered_json rows = ordered_json::array();
  for (const FidelityRow& r : f.rows) {
    ordered_json row = {{"name", r.name}, {"allowance", r.allowance}, {"n", r.n}};
    for (int s = 0; s < f.stages; ++s)
      row[kStageNames[s]] = {{"mean_abs", num(r.meanAbs[s])},
                             {"max_abs", num(r.maxAbs[s])},
                             {"within_allowance", num(double(r.within[s]) / r.n)}};
    rows.push_back(row);
  }
  ordered_json overall = ordered_json::object();
  for (int s = 0; s < f.stages; ++s)
    overall[kStageNames[s]] = {{"mean_abs_mm", num(f.meanAbs[s])},
                               {"max_abs_mm", num(f.maxAbs[s])},
                               {"body_mass_mean_abs_kg", num(f.massMeanAbs[s])},
                               {"within_allowance", num(double(f.within[s]) / f.pairs, 1e-6)}};
  return {{"cases", f.cases},         {"failed", f.failed}, {"pairs", f.pairs},
          {"converged", f.converged}, {"overall", overall}, {"measurements", rows}};
}

std::string fidelityMarkdown(const Fidelity& f) {
  std::ostringstream md;
  md << "| measurement | allowance | n |";
  for (int s = 0; s < f.stages; ++s) md << " " << kStageTitles[s] << " mean | max |";
  md << " within allowance (" << kStageTitles[f.stages - 1] << ") |\n|---|---|---|";
  for (int s = 0; s < f.stages; ++s) md << "---|---|";
  md << "---|\n";
  for (const FidelityRow& r : f.rows) {
    const bool kg = r.name == "body_mass";
    md << "| " << r.name << " | " << fmt(r.allowance, kg ? 1 : 0) << (kg ? " kg" : " mm") << " | "
       << r.n << " |";
    for (int s = 0; s < f.stages; ++s)
      md << " " << fmt(r.meanAbs[s], kg ? 3 : 2) << " | " << fmt(r.maxAbs[s], kg ? 3 : 2) << " |";
    md << " " << fmt(100.0 * r.within[f.stages - 1] / r.n, 1) << " % |\n";
  }
  md << "| **all lengths (mm)** | | " << f.pairs << " |";
  for (int s = 0; s < f.stages; ++s)
    md << " **" << fmt(f.meanAbs[s], 3) << "** | " << fmt(f.maxAbs[s], 1) << " |";
  md << " **" << fmt(100.0 * f.within[f.stages - 1] / f.pairs, 2) << " %** |\n\n";
  md << "Share of (case, measurement) pairs within the ISO 20685-1 allowance:";
  for (int s = 0; s < f.stages; ++s)
    md << " " << kStageTitles[s] << " " << fmt(100.0 * f.within[s] / f.pairs, 2) << " %"
       << (s + 1 < f.stages ? "," : ".");
  md << " Estimates that met every requested measurement within its allowance: " << f.converged
     << " of " << f.cases << (f.failed ? " (" + std::to_string(f.failed) + " failed)" : "")
     << ".\n\n";
  return md.str();
}

// Validity over a set of results: finite meshes, self-intersections, smoothness of stage 2.
ordered_json validityJson(const std::vector<CaseResult>& results, std::string* markdown) {
  std::size_t finite = 0, checked = 0, startAny = 0, endAny = 0, added = 0, armAdded = 0;
  std::size_t deeper = 0, n = 0;
  std::vector<double> umbrella, relUmbrella, stretch, maxDisp, linearR, pcaR;
  ordered_json failures = ordered_json::array();
  for (const CaseResult& r : results) {
    if (!r.ok) {
      failures.push_back(r.error);
      continue;
    }
    ++n;
    linearR.push_back(r.linearR);
    pcaR.push_back(r.pcaR);
    if (r.finite) ++finite;
    if (r.startPairs >= 0) {
      ++checked;
      if (r.startPairs > 0) ++startAny;
      if (r.endPairs > 0) ++endAny;
      if (r.endPairs > r.startPairs) ++added;
      if (r.endArmInside > r.startArmInside) ++armAdded;
      if (r.endMidlineMm > r.startMidlineMm + 0.5) ++deeper;
    }
    if (r.values.size() == kStages) {
      umbrella.push_back(r.displacement.maxLaplacianMm);
      maxDisp.push_back(r.displacement.maxMm);
      if (r.displacement.maxMm > 0)
        relUmbrella.push_back(r.displacement.maxLaplacianMm / r.displacement.maxMm);
      stretch.push_back(r.displacement.maxEdgeStretch);
    }
  }
  auto maxOf = [](const std::vector<double>& v) {
    return v.empty() ? kNaN : *std::max_element(v.begin(), v.end());
  };
  if (markdown) {
    std::ostringstream md;
    md << "Validity: " << finite << " of " << n << " bodies finite. Self-intersections (grid test, "
       << "head, hands and feet left out) checked on " << checked << ": " << startAny
       << " linear bodies and " << endAny << " final bodies have intersecting triangle pairs; "
       << "stage 2 added pairs on " << added << ", pushed arm vertices inside on " << armAdded
       << ", deepened the thigh/cleft contact by > 0.5 mm on " << deeper << ".";
    if (!umbrella.empty())
      md << " Stage-2 smoothness: max displacement median " << fmt(median(maxDisp), 1)
         << " mm (max " << fmt(maxOf(maxDisp), 1) << "), max umbrella median "
         << fmt(median(umbrella), 2) << " mm (max " << fmt(maxOf(umbrella), 2)
         << "), umbrella / max displacement median " << fmt(median(relUmbrella), 3) << " (max "
         << fmt(maxOf(relUmbrella), 3) << "), max edge stretch median " << fmt(median(stretch), 3)
         << " (max " << fmt(maxOf(stretch), 3) << ").";
    md << " Mahalanobis distance of the PCA weights: linear median " << fmt(median(linearR), 1)
       << " (max " << fmt(maxOf(linearR), 1) << "), after stage 1 median " << fmt(median(pcaR), 1)
       << " (max " << fmt(maxOf(pcaR), 1) << ").";
    if (!failures.empty()) md << " **" << failures.size() << " estimates failed.**";
    md << "\n\n";
    *markdown = md.str();
  }
  return {{"bodies", n},
          {"failed", failures},
          {"finite", finite},
          {"linear_mahalanobis", {{"median", num(median(linearR))}, {"max", num(maxOf(linearR))}}},
          {"pca_mahalanobis", {{"median", num(median(pcaR))}, {"max", num(maxOf(pcaR))}}},
          {"intersection_checked", checked},
          {"linear_with_intersections", startAny},
          {"final_with_intersections", endAny},
          {"stage2_added_intersections", added},
          {"stage2_added_arm_inside", armAdded},
          {"stage2_deepened_midline", deeper},
          {"max_displacement_mm", {{"median", num(median(maxDisp))}, {"max", num(maxOf(maxDisp))}}},
          {"max_umbrella_mm", {{"median", num(median(umbrella))}, {"max", num(maxOf(umbrella))}}},
          {"umbrella_over_max_displacement",
           {{"median", num(median(relUmbrella))}, {"max", num(maxOf(relUmbrella))}}},
          {"max_edge_stretch", {{"median", num(median(stretch))}, {"max", num(maxOf(stretch))}}}};
}

// ---------------------------------------------------------------- held-out population bodies

struct HeldOut {
  std::string source;  // in words
  std::vector<std::string> ids;
  std::vector<Mesh> bodies;
};

// The number after the last '-' of an id ("female-00018" and "female-18" agree), or −1.
long idNumber(const std::string& id) {
  const std::size_t dash = id.find_last_of('-');
  if (dash == std::string::npos || dash + 1 >= id.size()) return -1;
  char* end = nullptr;
  const long v = std::strtol(id.c_str() + dash + 1, &end, 10);
  return *end == '\0' ? v : -1;
}

// The held-out bodies from the population file (`bodyfit build-models`: fixed sliders, slider
// names, and per body its id and slider values).
Result<HeldOut> heldOutFromFile(const ShapeModel& model, const std::string& sex,
                                const std::string& path, const EvalOptions& options) {
  BODYFIT_ASSIGN_OR_RETURN(std::string text, io::readTextFile(path));
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  auto bad = [&](const std::string& what) {
    return Status(ErrorCode::kModelFormat, path + ": " + what);
  };
  if (doc.is_discarded() || !doc.is_object()) return bad("not a JSON object");
  if (!doc.contains("bodies") || !doc["bodies"].is_array() || !doc.contains("sliders") ||
      !doc["sliders"].is_array())
    return bad("no bodies / sliders arrays");
  if (doc.value("sex", sex) != sex) return bad("is the population of another sex");
  SliderValues fixed;
  if (doc.contains("fixed") && doc["fixed"].is_object())
    for (auto it = doc["fixed"].begin(); it != doc["fixed"].end(); ++it)
      fixed[it.key()] = it->get<double>();
  std::vector<std::string> sliderNames;
  for (const auto& s : doc["sliders"]) {
    if (!s.contains("name") || !s["name"].is_string()) return bad("a slider without a name");
    sliderNames.push_back(s["name"].get<std::string>());
  }
  const auto& bodies = doc["bodies"];
  HeldOut h;
  std::size_t matched = 0;
  for (std::size_t t = 0; t < model.testIndices().size(); ++t) {
    const std::size_t i = model.testIndices()[t];
    if (i >= bodies.size())
      return bad("has " + std::to_string(bodies.size()) + " bodies, the held-out split needs " +
                 std::to_string(i + 1));
    const auto& b = bodies[i];
    const std::string id = b.value("id", sex + "-" + std::to_string(i));
    if (t < model.testIds().size()) {
      if (idNumber(id) != idNumber(model.testIds()[t]) || idNumber(id) < 0)
        return bad("body " + std::to_string(i) + " is " + id + ", the model's held-out split " +
                   "recorded " + model.testIds()[t] + ": not the population it was trained on");
      ++matched;
    }
    if (!b.contains("sliders") || !b["sliders"].is_array() ||
        b["sliders"].size() != sliderNames.size())
      return bad("body " + id + " has no slider values for every slider");
    SliderValues values = fixed;
    for (std::size_t k = 0; k < sliderNames.size(); ++k)
      values[sliderNames[k]] = b["sliders"][k].get<double>();
    BODYFIT_ASSIGN_OR_RETURN(Mesh body, options.basis->build(values));
    h.ids.push_back(id);
    h.bodies.push_back(std::move(body));
    if (options.maxHeldOut > 0 && h.bodies.size() >= static_cast<std::size_t>(options.maxHeldOut))
      break;
  }
  h.source = "the model's own held-out split (" + std::to_string(model.testIndices().size()) +
             " bodies, never trained on), rebuilt from the slider values in `" + path + "`; " +
             std::to_string(matched) + " ids checked against the ones the model recorded";
  if (options.maxHeldOut > 0 && h.bodies.size() < model.testIndices().size())
    h.source += "; the first " + std::to_string(h.bodies.size()) + " evaluated";
  return h;
}

Result<HeldOut> heldOutBodies(const ShapeModel& model, const std::string& sex,
                              const nlohmann::json& provenance, const std::string& modelPath,
                              const EvalOptions& options) {
  HeldOut h;
  if (options.heldOut == HeldOutSource::kNone) return h;
  if (!options.basis)
    return Status(ErrorCode::kInvalidArgument, "held-out bodies need the body basis");
  if (options.heldOut == HeldOutSource::kAuto || options.heldOut == HeldOutSource::kFile) {
    std::string file = options.populationFile;
    if (file.empty()) {
      const nlohmann::json pop = provenance.value("population", nlohmann::json::object());
      if (pop.contains("file") && pop["file"].is_string()) {
        const std::size_t slash = modelPath.find_last_of('/');
        file = (slash == std::string::npos ? "" : modelPath.substr(0, slash + 1)) +
               pop["file"].get<std::string>();
      }
    }
    const bool exists = !file.empty() && io::readTextFile(file).isOk();
    if (exists) return heldOutFromFile(model, sex, file, options);
    if (options.heldOut == HeldOutSource::kFile)
      return Status(ErrorCode::kInvalidArgument,
                    "no population file for the held-out split" +
                        (file.empty() ? std::string(" (the provenance names none)")
                                      : ": " + file + " cannot be read"));
  }
  const bool rebuild = options.heldOut != HeldOutSource::kFresh;
  BODYFIT_ASSIGN_OR_RETURN(population::AnsurStats stats,
                           population::parseAnsurStats(options.ansurStatsJson, sex));
  BODYFIT_ASSIGN_OR_RETURN(Measurer measurer, Measurer::create(options.basis->templateMesh(),
                                                               options.populationDefinitions));
  population::PopulationOptions po;
  po.threads = options.threads;
  std::vector<std::size_t> pick;
  if (rebuild) {
    const nlohmann::json pop = provenance.value("population", nlohmann::json::object());
    if (!pop.contains("bodies") || !pop.contains("seed"))
      return Status(ErrorCode::kInvalidArgument,
                    "the model's provenance has no population {bodies, seed} to rebuild its "
                    "held-out split from (use --held-out fresh)");
    po.n = pop["bodies"].get<std::size_t>();
    po.seed = pop["seed"].get<uint64_t>();
    if (model.testIndices().empty())
      return Status(ErrorCode::kInvalidArgument, "the model records no held-out test split");
  } else {
    po.n = static_cast<std::size_t>(std::max(1, options.freshBodies));
    po.seed = options.freshSeed;
  }
  if (options.log)
    options.log("building the " + sex + " population (n " + std::to_string(po.n) + ", seed " +
                std::to_string(po.seed) + ")");
  BODYFIT_ASSIGN_OR_RETURN(population::Population pop,
                           population::buildPopulation(*options.basis, measurer, stats, po));
  if (rebuild) {
    for (std::size_t t = 0; t < model.testIndices().size(); ++t) {
      const std::size_t i = model.testIndices()[t];
      if (i >= pop.bodies.size())
        return Status(ErrorCode::kInvalidArgument,
                      "held-out index " + std::to_string(i) + " is beyond the rebuilt population");
      const std::string id = sex + "-" + std::to_string(pop.bodies[i].index);
      if (t < model.testIds().size() && idNumber(model.testIds()[t]) != idNumber(id))
        return Status(ErrorCode::kInvalidArgument,
                      "the rebuilt population does not reproduce the model's held-out split: "
                      "body " +
                          std::to_string(i) + " is " + id + ", the model recorded " +
                          model.testIds()[t]);
      pick.push_back(i);
    }
    h.source = "the model's own held-out split (" + std::to_string(pick.size()) +
               " bodies, never trained on), rebuilt with the population builder from the seed " +
               std::to_string(po.seed) + " and size " + std::to_string(po.n) +
               " in its provenance; every rebuilt id matches the recorded one";
  } else {
    for (std::size_t i = 0; i < pop.bodies.size(); ++i) pick.push_back(i);
    h.source = std::to_string(pick.size()) +
               " bodies freshly drawn by the population builder with seed " +
               std::to_string(po.seed) + " (not the model's: never trained on)";
  }
  if (options.maxHeldOut > 0 && pick.size() > static_cast<std::size_t>(options.maxHeldOut)) {
    pick.resize(static_cast<std::size_t>(options.maxHeldOut));
    h.source += "; the first " + std::to_string(pick.size()) + " evaluated";
  }
  for (std::size_t i : pick) {
    BODYFIT_ASSIGN_OR_RETURN(Mesh body, options.basis->build(population::bodySliders(pop, i)));
    h.ids.push_back(sex + "-" + std::to_string(pop.bodies[i].index));
    h.bodies.push_back(std::move(body));
  }
  return h;
}

// ---------------------------------------------------------------- ANSUR II subjects

struct Subjects {
  std::vector<std::vector<double>> eval, fit;  // model order, NaN: no ANSUR column
  std::vector<std::size_t> evalRows;
  std::size_t rows = 0;
};

Result<Subjects> ansurSubjects(const ShapeModel& model, const std::string& sex,
                               const EvalOptions& options) {
  std::string file;
  for (const auto& f : ansur::kSourceFiles)
    if (sex == f.sex) file = f.fileName;
  if (file.empty())
    return Status(ErrorCode::kInvalidArgument, "no ANSUR II file for sex '" + sex + "'");
  BODYFIT_ASSIGN_OR_RETURN(ansur::AnsurSample sample,
                           ansur::readAnsur(options.ansurDir + "/" + file));
  const std::vector<std::string> names = model.measurementNames();
  std::vector<int> column(names.size(), -1);
  for (std::size_t i = 0; i < names.size(); ++i)
    for (std::size_t v = 0; v < ansur::kVariables.size(); ++v)
      if (names[i] == ansur::kVariables[v].name) column[i] = static_cast<int>(v);
  std::vector<std::vector<double>> complete;
  for (const auto& subject : sample.values) {
    std::vector<double> row(names.size(), kNaN);
    bool ok = true;
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (column[i] < 0) continue;
      const auto& cell = subject[static_cast<std::size_t>(column[i])];
      if (!cell)
        ok = false;
      else
        row[i] = *cell;
    }
    if (ok) complete.push_back(row);
  }
  Subjects s;
  s.rows = complete.size();
  const std::size_t want =
      std::min<std::size_t>(complete.size() / 2, static_cast<std::size_t>(options.ansurSubjects));
  std::vector<bool> chosen(complete.size(), false);
  for (std::size_t k = 0; k < want; ++k) {
    const std::size_t r = static_cast<std::size_t>((k + 0.5) * complete.size() / want);
    chosen[r] = true;
    s.evalRows.push_back(r);
    s.eval.push_back(complete[r]);
  }
  for (std::size_t r = 0; r < complete.size(); ++r)
    if (!chosen[r]) s.fit.push_back(complete[r]);
  return s;
}

}  // namespace

std::vector<double> leastSquares(const std::vector<std::vector<double>>& x,
                                 const std::vector<double>& y) {
  const Eigen::Index n = static_cast<Eigen::Index>(x.size());
  const Eigen::Index p = n ? static_cast<Eigen::Index>(x[0].size()) : 0;
  Eigen::MatrixXd a(n, p + 1);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    a(i, 0) = 1;
    for (Eigen::Index j = 0; j < p; ++j) a(i, j + 1) = x[i][j];
    b[i] = y[i];
  }
  const Eigen::VectorXd c = a.colPivHouseholderQr().solve(b);
  return std::vector<double>(c.data(), c.data() + c.size());
}

namespace {

// Few inputs: the omitted measurements' prediction error against the subjects' own values.
struct FewRow {
  std::string name;
  double predicted = kNaN, achieved = kNaN, baseline = kNaN;  // mean |error|
  double rmsPredicted = kNaN, meanSd = kNaN;                  // calibration of the reported spread
};

ordered_json fewInputs(const ShapeModel& model, const std::vector<std::string>& subset,
                       const Subjects& subjects, const std::vector<CaseResult>& results,
                       std::string* markdown, double* ratioOut) {
  const std::vector<std::string> names = model.measurementNames();
  std::vector<int> givenIdx;
  for (const std::string& s : subset) givenIdx.push_back(model.measurementIndex(s));
  std::vector<FewRow> rows;
  std::vector<double> allPred, allBase, allAch;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (std::find(subset.begin(), subset.end(), names[i]) != subset.end()) continue;
    if (subjects.eval.empty() || !std::isfinite(subjects.eval[0][i])) continue;
    std::vector<std::vector<double>> x;
    std::vector<double> y;
    for (const auto& row : subjects.fit) {
      std::vector<double> xi;
      for (int g : givenIdx) xi.push_back(row[static_cast<std::size_t>(g)]);
      x.push_back(xi);
      y.push_back(row[i]);
    }
    const std::vector<double> coef = leastSquares(x, y);
    std::vector<double> ep, ea, eb, sq, sd;
    for (std::size_t c = 0; c < subjects.eval.size(); ++c) {
      const CaseResult& r = results[c];
      if (!r.ok) continue;
      const double truth = subjects.eval[c][i];
      auto it = r.predicted.find(names[i]);
      if (it != r.predicted.end()) {
        ep.push_back(std::abs(it->second.mean - truth));
        sq.push_back((it->second.mean - truth) * (it->second.mean - truth));
        sd.push_back(it->second.sd);
      }
      if (!r.values.empty()) ea.push_back(std::abs(r.values.back()[i] - truth));
      double b = coef[0];
      for (std::size_t g = 0; g < givenIdx.size(); ++g)
        b += coef[g + 1] * subjects.eval[c][static_cast<std::size_t>(givenIdx[g])];
      eb.push_back(std::abs(b - truth));
    }
    FewRow row{names[i], mean(ep), mean(ea), mean(eb), std::sqrt(mean(sq)), mean(sd)};
    if (names[i] != "body_mass") {
      allPred.push_back(row.predicted);
      allBase.push_back(row.baseline);
      allAch.push_back(row.achieved);
    }
    rows.push_back(row);
  }
  ordered_json jrows = ordered_json::array();
  std::ostringstream md;
  md << "| omitted measurement | model prediction mean \\|err\\| | body (stage 2) mean \\|err\\| | "
        "least squares on ANSUR mean \\|err\\| | prediction / LS | prediction RMS | mean "
        "reported SD |\n|---|---|---|---|---|---|---|\n";
  for (const FewRow& r : rows) {
    jrows.push_back({{"name", r.name},
                     {"prediction_mean_abs", num(r.predicted)},
                     {"body_mean_abs", num(r.achieved)},
                     {"least_squares_mean_abs", num(r.baseline)},
                     {"prediction_rms", num(r.rmsPredicted)},
                     {"mean_reported_sd", num(r.meanSd)}});
    const bool kg = r.name == "body_mass";
    md << "| " << r.name << " | " << fmt(r.predicted, kg ? 2 : 1) << " | "
       << fmt(r.achieved, kg ? 2 : 1) << " | " << fmt(r.baseline, kg ? 2 : 1) << " | "
       << fmt(r.predicted / r.baseline, 2) << " | " << fmt(r.rmsPredicted, kg ? 2 : 1) << " | "
       << fmt(r.meanSd, kg ? 2 : 1) << " |\n";
  }
  const double ratio = mean(allPred) / mean(allBase);
  md << "| **mean over lengths (mm)** | **" << fmt(mean(allPred), 1) << "** | "
     << fmt(mean(allAch), 1) << " | **" << fmt(mean(allBase), 1) << "** | " << fmt(ratio, 2)
     << " | | |\n\n";
  if (markdown) *markdown = md.str();
  if (ratioOut) *ratioOut = ratio;
  return {{"given", subset},
          {"subjects", subjects.eval.size()},
          {"baseline_fit_subjects", subjects.fit.size()},
          {"mean_abs_prediction_mm", num(mean(allPred))},
          {"mean_abs_body_mm", num(mean(allAch))},
          {"mean_abs_least_squares_mm", num(mean(allBase))},
          {"omitted", jrows}};
}

std::string joinNames(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& n : v) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// Mean per-vertex error per stage over held-out results.
std::vector<double> vertexErrors(const std::vector<CaseResult>& results, double* worst) {
  std::vector<std::vector<double>> per(kStages);
  double w = 0;
  for (const CaseResult& r : results)
    for (std::size_t s = 0; s < r.vertexErrorMm.size(); ++s) {
      per[s].push_back(r.vertexErrorMm[s]);
      if (s + 1 == r.vertexErrorMm.size()) w = std::max(w, r.vertexErrorMm[s]);
    }
  if (worst) *worst = w;
  std::vector<double> m;
  for (const auto& p : per)
    if (!p.empty()) m.push_back(mean(p));
  return m;
}

struct ModelSummary {
  std::string sex;
  double heldOutAll = kNaN, heldOutFive = kNaN, ansurMean = kNaN, ansurWithin = kNaN;
  double fewTwoRatio = kNaN, fewFiveRatio = kNaN;
  double linearMs = kNaN, pcaMs = kNaN, fullMs = kNaN, totalMs = kNaN;
};

// One model's part of the report as it is written: the JSON object, the Markdown section and the
// headline figures.
struct ModelReport {
  ordered_json json;
  std::ostringstream md;
  ModelSummary summary;
};

// What every part of one model's evaluation reads.
struct ModelUnderTest {
  const ModelInput* input = nullptr;
  const EvalOptions* options = nullptr;
  nlohmann::json provenance;
  std::string sex;
  std::unique_ptr<Estimator> estimator;
  std::unique_ptr<population::SelfIntersectionChecker> checker;  // null: not checked
  std::vector<std::string> names;  // the model's measurements, in model order

  const ShapeModel& model() const { return *input->model; }
  void log(const std::string& line) const {
    if (options->log) options->log(sex + ": " + line);
  }
  std::vector<CaseResult> run(const std::vector<Case>& cases, bool checkIntersections) const {
    return runCases(*estimator, checkIntersections ? checker.get() : nullptr, cases,
                    EstimateStages::kFull, options->threads, options->estimate, options->tuning);
  }
};

// An empty subset means every measurement.
bool inSubset(const std::string& name, const std::vector<std::string>& subset) {
  return subset.empty() || std::find(subset.begin(), subset.end(), name) != subset.end();
}

// The given values of one case. A value outside its plausible range (ShapeModel::plausibleRange)
// would be refused; the population builder makes a few such bodies (upper_arm_circumference
// where the arm presses on the chest), so such values are left out and counted.
class GivenValues {
 public:
  GivenValues(const ShapeModel& model, const std::vector<std::string>& names)
      : model_(model), names_(names) {}

  MeasurementValues operator()(const std::vector<double>& v,
                               const std::vector<std::string>& subset) {
    MeasurementValues m;
    for (std::size_t i = 0; i < names_.size(); ++i) {
      if (!std::isfinite(v[i]) || !inSubset(names_[i], subset)) continue;
      const PlausibleRange range = model_.plausibleRange(i);
      if (v[i] < range.min || v[i] > range.max) {
        ++leftOut_[names_[i]];
        continue;
      }
      m[names_[i]] = v[i];
    }
    return m;
  }
  // Per measurement, how many values were left out since the last reset.
  const std::map<std::string, std::size_t>& leftOut() const { return leftOut_; }
  void resetCounts() { leftOut_.clear(); }

 private:
  const ShapeModel& model_;
  const std::vector<std::string>& names_;
  std::map<std::string, std::size_t> leftOut_;
};

Result<ModelUnderTest> openModel(const ModelInput& input, const EvalOptions& options) {
  ModelUnderTest m;
  m.input = &input;
  m.options = &options;
  m.provenance = nlohmann::json::parse(input.model->provenanceJson(), nullptr, false);
  if (m.provenance.is_discarded() || !m.provenance.contains("sex") ||
      !m.provenance["sex"].is_string())
    return Status(ErrorCode::kInvalidArgument,
                  input.path + ": the model's provenance names no sex (female/male)");
  m.sex = m.provenance["sex"].get<std::string>();
  BODYFIT_ASSIGN_OR_RETURN(Estimator estimator, Estimator::create(*input.model));
  m.estimator = std::make_unique<Estimator>(std::move(estimator));
  if (options.checkIntersections) {
    BODYFIT_ASSIGN_OR_RETURN(population::SelfIntersectionChecker c,
                             population::SelfIntersectionChecker::create(
                                 input.model->meanMesh(), input.model->definitions()));
    m.checker = std::make_unique<population::SelfIntersectionChecker>(std::move(c));
  }
  m.names = input.model->measurementNames();
  return m;
}

void writeModelHeader(const ModelUnderTest& m, ModelReport& r) {
  const ShapeModel& model = m.model();
  r.md << "## " << m.sex << " (`" << m.input->path << "`)\n\n"
       << "K = " << model.components() << " components, " << model.trainingBodies()
       << " training bodies, " << model.vertexCount() << " vertices.\n\n";
  r.json["model"] = m.input->path;
  r.json["sex"] = m.sex;
  r.json["components"] = model.components();
  r.json["training_bodies"] = model.trainingBodies();
}

// The held-out bodies' measurements: the truth their estimates are read against.
Result<std::vector<std::vector<double>>> measureHeldOut(const ShapeModel& model,
                                                        const HeldOut& held) {
  BODYFIT_ASSIGN_OR_RETURN(Measurer measurer,
                           Measurer::create(model.meanMesh(), model.definitions()));
  std::vector<std::vector<double>> truth(held.bodies.size());
  for (std::size_t b = 0; b < held.bodies.size(); ++b) {
    auto v = measurer.measure(held.bodies[b]);
    if (!v.isOk()) return Status(v.status().code(), held.ids[b] + ": " + v.status().message());
    truth[b] = v.value();
  }
  return truth;
}

// The per-vertex errors of one held-out pass, and the text the report quotes beside them.
struct VertexErrorFigures {
  std::vector<double> perStage;
  double worst = 0;
  ordered_json json;
  std::string floorText;
};

VertexErrorFigures vertexErrorFigures(const ModelUnderTest& m,
                                      const std::vector<CaseResult>& results,
                                      const std::vector<std::string>& subset) {
  VertexErrorFigures f;
  f.perStage = vertexErrors(results, &f.worst);
  f.json = ordered_json::object();
  for (std::size_t s = 0; s < f.perStage.size(); ++s) f.json[kStageNames[s]] = num(f.perStage[s]);
  f.json["worst_body_full"] = num(f.worst);
  // The floor to read these against: the conditional mean's expected RMS distance under the
  // model's own Gaussian (an RMS, so a little above a mean distance of the same spread).
  std::vector<int> givenIndices;
  for (std::size_t i = 0; i < m.names.size(); ++i)
    if (inSubset(m.names[i], subset)) givenIndices.push_back(static_cast<int>(i));
  const double floorRms = expectedConditionalVertexRms(m.model(), givenIndices);
  f.json["expected_conditional_rms"] = num(floorRms);
  f.floorText = "; the model's own Gaussian expects the linear prediction to lie " + fmt(floorRms) +
                " mm RMS from the true body";
  return f;
}

void reportHeldOutAllGiven(const ModelUnderTest& m, const std::vector<Case>& cases,
                           const std::vector<CaseResult>& results, const VertexErrorFigures& ve,
                           double projectionMm, const GivenValues& given, ordered_json& hj,
                           ModelReport& r) {
  const Fidelity f = fidelity(m.model(), cases, results);
  std::string vmd;
  hj["all_given"] = {{"fidelity", fidelityJson(f)},
                     {"vertex_error_mm", ve.json},
                     {"validity", validityJson(results, &vmd)}};
  ordered_json left = ordered_json::object();
  for (const auto& [n, c] : given.leftOut()) left[n] = c;
  hj["all_given"]["left_out_of_range"] = left;
  r.md << "All " << m.names.size() << " measurements given (measured on the true body)";
  if (!given.leftOut().empty()) {
    r.md << "; left out because the true body's value is outside its plausible range:";
    for (const auto& [n, c] : given.leftOut()) r.md << " " << n << " on " << c << " bodies";
  }
  r.md << ":\n\n" << fidelityMarkdown(f) << vmd;
  const std::vector<double>& e = ve.perStage;
  r.summary.heldOutAll = e.size() == kStages ? e[2] : kNaN;
  r.md << "Mean per-vertex distance to the true body, all measurements given: linear " << fmt(e[0])
       << " mm, stage 1 " << fmt(e[1]) << " mm, stage 2 " << fmt(e[2]) << " mm (worst body "
       << fmt(ve.worst) << " mm); the PCA projection of the true body "
       << "(the model's floor) " << fmt(projectionMm) << " mm" << ve.floorText << ".\n\n";
}

void reportHeldOutSubset(const std::vector<std::string>& subset, const VertexErrorFigures& ve,
                         ordered_json& hj, ModelReport& r) {
  const std::vector<double>& e = ve.perStage;
  hj["subsets"].push_back({{"given", subset}, {"vertex_error_mm", ve.json}});
  if (subset.size() == kFewFive.size()) r.summary.heldOutFive = e.size() == 3 ? e[2] : kNaN;
  r.md << "Given only {" << joinNames(subset) << "}: mean per-vertex distance linear " << fmt(e[0])
       << " mm, stage 1 " << fmt(e[1]) << " mm, stage 2 " << fmt(e[2]) << " mm (worst body "
       << fmt(ve.worst) << " mm)" << ve.floorText << ".\n\n";
}

// Held-out population bodies: all measurements given, then the five, then the two.
Status evaluateHeldOut(const ModelUnderTest& m, GivenValues& given, ModelReport& r) {
  const ShapeModel& model = m.model();
  BODYFIT_ASSIGN_OR_RETURN(HeldOut held,
                           heldOutBodies(model, m.sex, m.provenance, m.input->path, *m.options));
  if (held.bodies.empty()) return Status::ok();
  m.log("held-out: " + std::to_string(held.bodies.size()) + " bodies");
  BODYFIT_ASSIGN_OR_RETURN(auto truth, measureHeldOut(model, held));
  std::vector<double> projection;
  for (const Mesh& body : held.bodies)
    projection.push_back(meanVertexDistance(model.reconstruct(model.project(body)), body));
  ordered_json hj = {{"source", held.source},
                     {"bodies", held.bodies.size()},
                     {"ids", held.ids},
                     {"pca_projection_vertex_error_mm", num(mean(projection))}};
  r.md << "### Held-out population bodies\n\n" << held.source << ".\n\n";
  given.resetCounts();
  const std::vector<std::vector<std::string>> subsets = {{}, kFewFive, kFewTwo};
  for (const auto& subset : subsets) {
    std::vector<Case> cases;
    for (std::size_t b = 0; b < held.bodies.size(); ++b)
      cases.push_back({held.ids[b], given(truth[b], subset), truth[b], &held.bodies[b]});
    const std::vector<CaseResult> results = m.run(cases, subset.empty());
    const VertexErrorFigures ve = vertexErrorFigures(m, results, subset);
    if (subset.empty())
      reportHeldOutAllGiven(m, cases, results, ve, mean(projection), given, hj, r);
    else
      reportHeldOutSubset(subset, ve, hj, r);
  }
  r.json["held_out"] = hj;
  return Status::ok();
}

std::vector<Case> ansurCases(const Subjects& subjects, GivenValues& given,
                             const std::vector<std::string>& subset) {
  std::vector<Case> cases;
  for (std::size_t c = 0; c < subjects.eval.size(); ++c)
    cases.push_back({"ansur-" + std::to_string(subjects.evalRows[c]),
                     given(subjects.eval[c], subset), subjects.eval[c], nullptr});
  return cases;
}

// ANSUR II subjects, every catalogue measurement ANSUR has.
void evaluateAnsur(const ModelUnderTest& m, const Subjects& subjects, GivenValues& given,
                   ModelReport& r) {
  m.log("ANSUR II: " + std::to_string(subjects.eval.size()) + " subjects");
  const std::vector<Case> cases = ansurCases(subjects, given, {});
  const std::vector<CaseResult> results = m.run(cases, true);
  const Fidelity f = fidelity(m.model(), cases, results);
  std::string vmd;
  r.json["ansur"] = {
      {"subjects", cases.size()},
      {"complete_subjects_in_file", subjects.rows},
      {"selection", "evenly spaced through the CSV: row floor((k + 0.5) · n / count)"},
      {"fidelity", fidelityJson(f)},
      {"validity", validityJson(results, &vmd)}};
  r.summary.ansurMean = f.meanAbs[2];
  r.summary.ansurWithin = double(f.within[2]) / f.pairs;
  r.md << "### ANSUR II subjects, every catalogue measurement ANSUR has\n\n"
       << cases.size() << " of the " << subjects.rows
       << " subjects (evenly spaced through the CSV), " << f.rows.size()
       << " measurements each (upper_arm_circumference has no ANSUR column).\n\n"
       << fidelityMarkdown(f) << vmd;
}

// Few inputs: the omitted measurements against the least-squares floor.
void evaluateFewInputs(const ModelUnderTest& m, const Subjects& subjects, GivenValues& given,
                       ModelReport& r) {
  r.md << "### Few inputs on ANSUR II: the omitted measurements\n\n"
       << "The model's conditional-Gaussian prediction (mean) and the measurement of the stage-2 "
       << "body against each subject's own value; baseline: ordinary least squares of each omitted "
       << "measurement on the given ones, fitted on the other " << subjects.fit.size()
       << " ANSUR II subjects of this sex (disjoint from the evaluated " << subjects.eval.size()
       << ").\n\n";
  const std::vector<std::vector<std::string>> few = {kFewTwo, kFewFive};
  for (const auto& subset : few) {
    const std::vector<CaseResult> results = m.run(ansurCases(subjects, given, subset), false);
    std::string fmd;
    double ratio = kNaN;
    r.json["few_inputs"].push_back(fewInputs(m.model(), subset, subjects, results, &fmd, &ratio));
    (subset.size() == 2 ? r.summary.fewTwoRatio : r.summary.fewFiveRatio) = ratio;
    r.md << "Given {" << joinNames(subset) << "}:\n\n" << fmd;
  }
}

// Per-stage times (ms) of the timing pass.
struct StageTimes {
  std::vector<double> linear, pca, full, measure, total;
  std::vector<double> linearFive;  // the linear stage alone, the five given
};

StageTimes timeStages(const ModelUnderTest& m, const Subjects& subjects, GivenValues& given,
                      std::size_t n) {
  const EstimateOptions& options = m.options->estimate;
  StageTimes t;
  for (std::size_t c = 0; c < n; ++c) {
    auto e = m.estimator->estimate(given(subjects.eval[c], {}), options, m.options->tuning);
    if (!e.isOk()) continue;
    const StageTiming& s = e.value().timings;
    t.linear.push_back(s.linearMs);
    t.pca.push_back(s.pcaMs);
    t.full.push_back(s.fullMs);
    t.measure.push_back(s.measureMs);
    t.total.push_back(s.linearMs + s.pcaMs + s.fullMs + s.measureMs);
  }
  EstimateOptions linearOnly = options;
  linearOnly.stages = EstimateStages::kLinear;
  for (std::size_t c = 0; c < n; ++c) {
    auto e =
        m.estimator->estimate(given(subjects.eval[c], kFewFive), linearOnly, m.options->tuning);
    if (e.isOk()) t.linearFive.push_back(e.value().timings.linearMs);
  }
  return t;
}

// Timing: one thread, all measurements given.
void evaluateTiming(const ModelUnderTest& m, const Subjects& subjects, GivenValues& given,
                    ModelReport& r) {
  const std::size_t n = std::min<std::size_t>(subjects.eval.size(),
                                              static_cast<std::size_t>(m.options->timingSubjects));
  const StageTimes t = timeStages(m, subjects, given, n);
  r.summary.linearMs = median(t.linear);
  r.summary.pcaMs = median(t.pca);
  r.summary.fullMs = median(t.full);
  r.summary.totalMs = median(t.total);
  r.json["timing_ms"] = {{"subjects", n},
                         {"threads", 1},
                         {"linear_all_given", num(median(t.linear))},
                         {"linear_five_given", num(median(t.linearFive))},
                         {"pca", num(median(t.pca))},
                         {"full", num(median(t.full))},
                         {"measure", num(median(t.measure))},
                         {"total", num(median(t.total))}};
  r.md << "### Time per stage\n\nMedians over the first " << n
       << " evaluated ANSUR II subjects, all measurements given, one thread, native: linear "
       << fmt(median(t.linear), 3) << " ms (" << fmt(median(t.linearFive), 3)
       << " ms with the five), stage 1 " << fmt(median(t.pca), 1) << " ms, stage 2 "
       << fmt(median(t.full), 1) << " ms, measuring the result " << fmt(median(t.measure), 1)
       << " ms; total " << fmt(median(t.total), 1) << " ms. (The machine is shared: compare "
       << "ratios, not absolute times.)\n\n";
}

// One model: held-out bodies, ANSUR II subjects, few inputs, timing, in that order.
Status evaluateModel(const ModelInput& input, const EvalOptions& options, ModelReport& r) {
  BODYFIT_ASSIGN_OR_RETURN(ModelUnderTest m, openModel(input, options));
  r.summary.sex = m.sex;
  GivenValues given(m.model(), m.names);
  writeModelHeader(m, r);
  BODYFIT_RETURN_IF_ERROR(evaluateHeldOut(m, given, r));
  BODYFIT_ASSIGN_OR_RETURN(Subjects subjects, ansurSubjects(m.model(), m.sex, options));
  evaluateAnsur(m, subjects, given, r);
  evaluateFewInputs(m, subjects, given, r);
  evaluateTiming(m, subjects, given, r);
  return Status::ok();
}

}  // namespace

Result<EvalReport> evaluate(const std::vector<ModelInput>& models, const EvalOptions& options) {
  if (models.empty() || options.ansurSubjects < 1 || options.threads < 1)
    return Status(ErrorCode::kInvalidArgument,
                  "eval needs at least one model, ansurSubjects ≥ 1 and threads ≥ 1");
  ordered_json j;
  j["tool"] = "bodyfit eval";
  j["estimate_defaults"] = {{"stages", "full"},
                            {"pca_iterations", options.tuning.pcaIterations},
                            {"prior_weight", options.tuning.priorWeight},
                            {"refine_iterations", options.tuning.refineIterations},
                            {"observation_noise", options.tuning.observationNoise},
                            {"max_mahalanobis", options.tuning.maxMahalanobis},
                            {"pca_solver", "Gauss-Newton"},
                            {"refine_method", "constrained Gauss-Newton"}};
  std::string body;
  std::vector<ModelSummary> summaries;
  for (const ModelInput& m : models) {
    ModelReport r;
    BODYFIT_RETURN_IF_ERROR(evaluateModel(m, options, r));
    j["models"].push_back(r.json);
    body += r.md.str();
    summaries.push_back(r.summary);
  }
  std::ostringstream md;
  md << "# Evaluation of estimation\n\n"
     << "Written by `bodyfit eval` (tools/eval/eval.h); the JSON twin holds every figure. "
     << "Method: docs/method.md §5, issue 5. Errors are |achieved − requested|, "
     << "achieved measured on the output mesh with the same engine; vertex errors are mean "
     << "per-vertex distances to the true body. Defaults: stages full, stage 1 "
     << "Levenberg–Marquardt (≤ " << options.tuning.pcaIterations
     << " iterations) with prior weight " << options.tuning.priorWeight
     << ", stage 2 constrained Gauss–Newton, ≤ " << options.tuning.refineIterations
     << " outer iterations, then untangling " << (options.tuning.untangle ? "on" : "off") << ".\n\n"
     << "## Headline\n\n"
     << "| model | held-out vertex error, all given | with the five | ANSUR mean \\|err\\| "
        "after stage 2 | ANSUR pairs within allowance | few inputs / LS floor (2; 5) | "
        "median ms linear / stage 1 / stage 2 / total |\n|---|---|---|---|---|---|---|\n";
  for (const ModelSummary& s : summaries)
    md << "| " << s.sex << " | " << fmt(s.heldOutAll) << " mm | " << fmt(s.heldOutFive) << " mm | "
       << fmt(s.ansurMean, 3) << " mm | " << fmt(100 * s.ansurWithin, 2) << " % | "
       << fmt(s.fewTwoRatio) << "; " << fmt(s.fewFiveRatio) << " | " << fmt(s.linearMs, 3) << " / "
       << fmt(s.pcaMs, 1) << " / " << fmt(s.fullMs, 1) << " / " << fmt(s.totalMs, 1) << " |\n";
  md << "\nGoals (issue 5): ANSUR mean ≤ 1 mm and ≥ 99 % within allowance after stage 2; "
     << "held-out vertex error ≤ 5 mm (all) and ≤ 10 mm (the five); few-input predictions at or "
     << "below the least-squares floor (ratio ≤ 1); linear ≤ 1 ms, full ≤ 25 ms.\n\n"
     << body;
  return EvalReport{md.str(), j.dump(2) + "\n"};
}

}  // namespace bodyfit::eval
