// `bodyfit eval` (eval.h): held-out population bodies, ANSUR II subjects, few inputs against a
// least-squares floor, per-stage timing; a Markdown and a JSON report.
#include "eval/eval.h"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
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
                                 const EstimateOptions& base) {
  std::vector<CaseResult> out(cases.size());
  EstimateOptions options = base;
  options.stages = stages;
  options.keepStages = true;
  parallelFor(cases.size(), threads, [&](std::size_t i) {
    const Case& c = cases[i];
    CaseResult& r = out[i];
    auto e = estimator.estimate(c.given, options);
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

Result<std::pair<ordered_json, std::string>> evaluateModel(const ModelInput& input,
                                                           const EvalOptions& options,
                                                           ModelSummary* summary) {
  const ShapeModel& model = *input.model;
  const nlohmann::json provenance = nlohmann::json::parse(model.provenanceJson(), nullptr, false);
  if (provenance.is_discarded() || !provenance.contains("sex") || !provenance["sex"].is_string())
    return Status(ErrorCode::kInvalidArgument,
                  input.path + ": the model's provenance names no sex (female/male)");
  const std::string sex = provenance["sex"].get<std::string>();
  summary->sex = sex;
  auto log = [&](const std::string& s) {
    if (options.log) options.log(sex + ": " + s);
  };
  BODYFIT_ASSIGN_OR_RETURN(Estimator estimator, Estimator::create(model));
  std::unique_ptr<population::SelfIntersectionChecker> checker;
  if (options.checkIntersections) {
    BODYFIT_ASSIGN_OR_RETURN(
        population::SelfIntersectionChecker c,
        population::SelfIntersectionChecker::create(model.meanMesh(), model.definitions()));
    checker = std::make_unique<population::SelfIntersectionChecker>(std::move(c));
  }
  const std::vector<std::string> names = model.measurementNames();
  // The given values of one case. A value outside its plausible range (ShapeModel::plausibleRange)
  // would be refused; the population builder makes a few such bodies (upper_arm_circumference
  // of 84–148 mm where the arm presses on the chest), so such values are left out and counted.
  std::size_t outOfRange = 0;
  std::map<std::string, std::size_t> outOfRangeBy;
  auto valuesOf = [&](const std::vector<double>& v, const std::vector<std::string>& subset) {
    MeasurementValues m;
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (!std::isfinite(v[i]) ||
          !(subset.empty() || std::find(subset.begin(), subset.end(), names[i]) != subset.end()))
        continue;
      const PlausibleRange range = model.plausibleRange(i);
      if (v[i] < range.min || v[i] > range.max) {
        ++outOfRange;
        ++outOfRangeBy[names[i]];
        continue;
      }
      m[names[i]] = v[i];
    }
    return m;
  };

  ordered_json j;
  std::ostringstream md;
  md << "## " << sex << " (`" << input.path << "`)\n\n"
     << "K = " << model.components() << " components, " << model.trainingBodies()
     << " training bodies, " << model.vertexCount() << " vertices.\n\n";
  j["model"] = input.path;
  j["sex"] = sex;
  j["components"] = model.components();
  j["training_bodies"] = model.trainingBodies();

  // Held-out population bodies.
  BODYFIT_ASSIGN_OR_RETURN(HeldOut held,
                           heldOutBodies(model, sex, provenance, input.path, options));
  if (!held.bodies.empty()) {
    log("held-out: " + std::to_string(held.bodies.size()) + " bodies");
    BODYFIT_ASSIGN_OR_RETURN(Measurer measurer,
                             Measurer::create(model.meanMesh(), model.definitions()));
    std::vector<std::vector<double>> truth(held.bodies.size());
    for (std::size_t b = 0; b < held.bodies.size(); ++b) {
      auto v = measurer.measure(held.bodies[b]);
      if (!v.isOk()) return Status(v.status().code(), held.ids[b] + ": " + v.status().message());
      truth[b] = v.value();
    }
    std::vector<double> projection;
    for (const Mesh& body : held.bodies)
      projection.push_back(meanVertexDistance(model.reconstruct(model.project(body)), body));
    ordered_json hj = {{"source", held.source},
                       {"bodies", held.bodies.size()},
                       {"ids", held.ids},
                       {"pca_projection_vertex_error_mm", num(mean(projection))}};
    md << "### Held-out population bodies\n\n" << held.source << ".\n\n";
    outOfRange = 0;
    outOfRangeBy.clear();
    const std::vector<std::vector<std::string>> subsets = {{}, kFewFive, kFewTwo};
    for (const auto& subset : subsets) {
      std::vector<Case> cases;
      for (std::size_t b = 0; b < held.bodies.size(); ++b)
        cases.push_back({held.ids[b], valuesOf(truth[b], subset), truth[b], &held.bodies[b]});
      const std::vector<CaseResult> results =
          runCases(estimator, subset.empty() ? checker.get() : nullptr, cases,
                   EstimateStages::kFull, options.threads, options.estimate);
      double worst = 0;
      const std::vector<double> ve = vertexErrors(results, &worst);
      ordered_json vej = ordered_json::object();
      for (std::size_t s = 0; s < ve.size(); ++s) vej[kStageNames[s]] = num(ve[s]);
      vej["worst_body_full"] = num(worst);
      // The floor to read these against: the conditional mean's expected RMS distance under the
      // model's own Gaussian (an RMS, so a little above a mean distance of the same spread).
      std::vector<int> givenIndices;
      for (std::size_t i = 0; i < names.size(); ++i)
        if (subset.empty() || std::find(subset.begin(), subset.end(), names[i]) != subset.end())
          givenIndices.push_back(static_cast<int>(i));
      const double floorRms = expectedConditionalVertexRms(model, givenIndices);
      vej["expected_conditional_rms"] = num(floorRms);
      const std::string floorText =
          "; the model's own Gaussian expects the linear prediction to lie " + fmt(floorRms) +
          " mm RMS from the true body";
      if (subset.empty()) {
        const Fidelity f = fidelity(model, cases, results);
        std::string vmd;
        hj["all_given"] = {{"fidelity", fidelityJson(f)},
                           {"vertex_error_mm", vej},
                           {"validity", validityJson(results, &vmd)}};
        ordered_json left = ordered_json::object();
        for (const auto& [n, c] : outOfRangeBy) left[n] = c;
        hj["all_given"]["left_out_of_range"] = left;
        md << "All " << names.size() << " measurements given (measured on the true body)";
        if (outOfRange) {
          md << "; left out because the true body's value is outside its plausible range:";
          for (const auto& [n, c] : outOfRangeBy) md << " " << n << " on " << c << " bodies";
        }
        md << ":\n\n" << fidelityMarkdown(f) << vmd;
        summary->heldOutAll = ve.size() == kStages ? ve[2] : kNaN;
        md << "Mean per-vertex distance to the true body, all measurements given: linear "
           << fmt(ve[0]) << " mm, stage 1 " << fmt(ve[1]) << " mm, stage 2 " << fmt(ve[2])
           << " mm (worst body " << fmt(worst) << " mm); the PCA projection of the true body "
           << "(the model's floor) " << fmt(mean(projection)) << " mm" << floorText << ".\n\n";
      } else {
        hj["subsets"].push_back({{"given", subset}, {"vertex_error_mm", vej}});
        if (subset.size() == kFewFive.size()) summary->heldOutFive = ve.size() == 3 ? ve[2] : kNaN;
        md << "Given only {" << joinNames(subset) << "}: mean per-vertex distance linear "
           << fmt(ve[0]) << " mm, stage 1 " << fmt(ve[1]) << " mm, stage 2 " << fmt(ve[2])
           << " mm (worst body " << fmt(worst) << " mm)" << floorText << ".\n\n";
      }
    }
    j["held_out"] = hj;
  }

  // ANSUR II subjects.
  BODYFIT_ASSIGN_OR_RETURN(Subjects subjects, ansurSubjects(model, sex, options));
  log("ANSUR II: " + std::to_string(subjects.eval.size()) + " subjects");
  {
    std::vector<Case> cases;
    for (std::size_t c = 0; c < subjects.eval.size(); ++c)
      cases.push_back({"ansur-" + std::to_string(subjects.evalRows[c]),
                       valuesOf(subjects.eval[c], {}), subjects.eval[c], nullptr});
    const std::vector<CaseResult> results = runCases(
        estimator, checker.get(), cases, EstimateStages::kFull, options.threads, options.estimate);
    const Fidelity f = fidelity(model, cases, results);
    std::string vmd;
    j["ansur"] = {{"subjects", cases.size()},
                  {"complete_subjects_in_file", subjects.rows},
                  {"selection", "evenly spaced through the CSV: row floor((k + 0.5) · n / count)"},
                  {"fidelity", fidelityJson(f)},
                  {"validity", validityJson(results, &vmd)}};
    summary->ansurMean = f.meanAbs[2];
    summary->ansurWithin = double(f.within[2]) / f.pairs;
    md << "### ANSUR II subjects, every catalogue measurement ANSUR has\n\n"
       << cases.size() << " of the " << subjects.rows
       << " subjects (evenly spaced through the CSV), " << f.rows.size()
       << " measurements each (upper_arm_circumference has no ANSUR column).\n\n"
       << fidelityMarkdown(f) << vmd;
  }

  // Few inputs.
  md << "### Few inputs on ANSUR II: the omitted measurements\n\n"
     << "The model's conditional-Gaussian prediction (mean) and the measurement of the stage-2 "
     << "body against each subject's own value; baseline: ordinary least squares of each omitted "
     << "measurement on the given ones, fitted on the other " << subjects.fit.size()
     << " ANSUR II subjects of this sex (disjoint from the evaluated " << subjects.eval.size()
     << ").\n\n";
  const std::vector<std::vector<std::string>> few = {kFewTwo, kFewFive};
  for (const auto& subset : few) {
    std::vector<Case> cases;
    for (std::size_t c = 0; c < subjects.eval.size(); ++c)
      cases.push_back({"ansur-" + std::to_string(subjects.evalRows[c]),
                       valuesOf(subjects.eval[c], subset), subjects.eval[c], nullptr});
    const std::vector<CaseResult> results = runCases(
        estimator, nullptr, cases, EstimateStages::kFull, options.threads, options.estimate);
    std::string fmd;
    double ratio = kNaN;
    j["few_inputs"].push_back(fewInputs(model, subset, subjects, results, &fmd, &ratio));
    (subset.size() == 2 ? summary->fewTwoRatio : summary->fewFiveRatio) = ratio;
    md << "Given {" << joinNames(subset) << "}:\n\n" << fmd;
  }

  // Timing: one thread, all measurements given.
  {
    const std::size_t n = std::min<std::size_t>(subjects.eval.size(),
                                                static_cast<std::size_t>(options.timingSubjects));
    std::vector<double> lin, pca, full, meas, total;
    for (std::size_t c = 0; c < n; ++c) {
      auto e = estimator.estimate(valuesOf(subjects.eval[c], {}), options.estimate);
      if (!e.isOk()) continue;
      const StageTiming& t = e.value().timings;
      lin.push_back(t.linearMs);
      pca.push_back(t.pcaMs);
      full.push_back(t.fullMs);
      meas.push_back(t.measureMs);
      total.push_back(t.linearMs + t.pcaMs + t.fullMs + t.measureMs);
    }
    std::vector<double> linOnly;
    EstimateOptions lo = options.estimate;
    lo.stages = EstimateStages::kLinear;
    for (std::size_t c = 0; c < n; ++c) {
      auto e = estimator.estimate(valuesOf(subjects.eval[c], kFewFive), lo);
      if (e.isOk()) linOnly.push_back(e.value().timings.linearMs);
    }
    summary->linearMs = median(lin);
    summary->pcaMs = median(pca);
    summary->fullMs = median(full);
    summary->totalMs = median(total);
    j["timing_ms"] = {{"subjects", n},
                      {"threads", 1},
                      {"linear_all_given", num(median(lin))},
                      {"linear_five_given", num(median(linOnly))},
                      {"pca", num(median(pca))},
                      {"full", num(median(full))},
                      {"measure", num(median(meas))},
                      {"total", num(median(total))}};
    md << "### Time per stage\n\nMedians over the first " << n
       << " evaluated ANSUR II subjects, all measurements given, one thread, native: linear "
       << fmt(median(lin), 3) << " ms (" << fmt(median(linOnly), 3)
       << " ms with the five), stage 1 " << fmt(median(pca), 1) << " ms, stage 2 "
       << fmt(median(full), 1) << " ms, measuring the result " << fmt(median(meas), 1)
       << " ms; total " << fmt(median(total), 1) << " ms. (The machine is shared: compare "
       << "ratios, not absolute times.)\n\n";
  }
  return std::make_pair(j, md.str());
}

}  // namespace

Result<EvalReport> evaluate(const std::vector<ModelInput>& models, const EvalOptions& options) {
  if (models.empty() || options.ansurSubjects < 1 || options.threads < 1)
    return Status(ErrorCode::kInvalidArgument,
                  "eval needs at least one model, ansurSubjects ≥ 1 and threads ≥ 1");
  ordered_json j;
  j["tool"] = "bodyfit eval";
  j["estimate_defaults"] = {
      {"stages", "full"},
      {"pca_iterations", options.estimate.pcaIterations},
      {"prior_weight", options.estimate.priorWeight},
      {"refine_iterations", options.estimate.refineIterations},
      {"observation_noise", options.estimate.observationNoise},
      {"max_mahalanobis", options.estimate.maxMahalanobis},
      {"pca_solver", options.estimate.pcaSolver == PcaSolver::kLbfgs ? "L-BFGS" : "Gauss-Newton"},
      {"refine_method", "constrained Gauss-Newton"}};
  std::string body;
  std::vector<ModelSummary> summaries;
  for (const ModelInput& m : models) {
    ModelSummary s;
    BODYFIT_ASSIGN_OR_RETURN(auto one, evaluateModel(m, options, &s));
    j["models"].push_back(one.first);
    body += one.second;
    summaries.push_back(s);
  }
  std::ostringstream md;
  md << "# Evaluation of estimation\n\n"
     << "Written by `bodyfit eval` (tools/eval/eval.h); the JSON twin holds every figure. "
     << "Method: ../shared/docs/METHOD.md §5, issue 5. Errors are |achieved − requested|, "
     << "achieved measured on the output mesh with the same engine; vertex errors are mean "
     << "per-vertex distances to the true body. Defaults: stages full, stage 1 "
     << (options.estimate.pcaSolver == PcaSolver::kGaussNewton ? "Levenberg–Marquardt" : "L-BFGS")
     << " (≤ " << options.estimate.pcaIterations << " iterations) with prior weight "
     << options.estimate.priorWeight << ", stage 2 constrained Gauss–Newton, ≤ "
     << options.estimate.refineIterations << " outer iterations, then untangling "
     << (options.estimate.untangle ? "on" : "off") << ".\n\n"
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
