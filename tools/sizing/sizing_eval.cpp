#include "sizing/sizing_eval.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

namespace bodyfit::sizing_tools {
namespace {

using ordered_json = nlohmann::ordered_json;

constexpr int kSets = 5;  // {stature, body_mass}; + primary; + 1, 2, 3 ask-next answers
constexpr const char* kSetNames[kSets] = {"stature, body_mass", "+ primary", "+ 1 ask-next",
                                          "+ 2 ask-next", "+ 3 ask-next"};
constexpr int kMaxAsks = 5;
constexpr double kConfident = 0.8;
constexpr int kBins = 10;

// A standard normal for (subject row, measurement): the noise of one entry, the same in every set.
double noiseDraw(std::size_t row, int measurement) {
  uint64_t z = 0x2545F4914F6CDD1Dull ^ (static_cast<uint64_t>(row) << 8) ^
               static_cast<uint64_t>(measurement);
  auto next = [&z] {
    z += 0x9E3779B97F4A7C15ull;
    uint64_t x = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return (static_cast<double>((x ^ (x >> 31)) >> 11) + 0.5) / 9007199254740992.0;
  };
  const double u = next(), v = next();
  return std::sqrt(-2 * std::log(u)) * std::cos(6.283185307179586 * v);
}

struct Outcome {
  bool valid = false;
  int truth = -1;
  // [noisy][set]
  std::vector<double> probability[2][kSets];
  int best[2][kSets] = {}, runner[2][kSets] = {};
  int lookup[2] = {-1, -1}, lookupTwo[2] = {-1, -1}, pointTwo[2] = {}, pointPrimary[2] = {};
  int inputsToConfident[2] = {}, stopBest[2] = {};  // inputs −1: never
};

class SubjectRun {
 public:
  SubjectRun(const ChartInput& in, const Subject& s) : in_(in), s_(s) {}

  Outcome run() {
    Outcome o;
    const SizeChart& chart = in_.chart;
    const std::string& primary =
        chart.dimensions[static_cast<std::size_t>(chart.primary)].measurement;
    std::vector<std::string> needed = {"stature", "body_mass"};
    for (const ChartDimension& d : chart.dimensions) needed.push_back(d.measurement);
    for (const std::string& n : needed)
      if (!inRange(n)) return o;
    SizeRequest exact;
    for (const ChartDimension& d : chart.dimensions)
      exact.entered[d.measurement] = s_.values.at(d.measurement);
    exact.entrySdOverride = 0;
    exact.askNext = false;
    Result<Recommendation> truth = recommendSize(*in_.model, chart, exact);
    if (!truth.isOk()) return o;
    o.truth = truth.value().best;
    for (int noisy = 0; noisy < 2; ++noisy) {
      noisy_ = noisy == 1;
      SizeRequest base;
      base.entered = {{"stature", entry("stature")}, {"body_mass", entry("body_mass")}};
      // Exact entries are declared exact: calibration is judged where the engine's noise
      // assumption holds (the noisy runs add the noise it assumes).
      base.entrySdOverride = noisy_ ? -1 : 0;
      // The ask-next sequence from {stature, body_mass}: sets 0, 2, 3, 4 and the stop count.
      SizeRequest asking = base;
      o.inputsToConfident[noisy] = -1;
      int lastBest = -1;
      for (int asks = 0; asks <= kMaxAsks; ++asks) {
        Result<Recommendation> r = recommendSize(*in_.model, chart, asking);
        if (!r.isOk()) return o;
        const Recommendation& rec = r.value();
        if (asks <= 3) record(o, noisy, asks == 0 ? 0 : asks + 1, rec);
        lastBest = rec.best;
        if (o.inputsToConfident[noisy] < 0 && probabilityOfBest(rec) >= kConfident) {
          o.inputsToConfident[noisy] = static_cast<int>(asking.entered.size());
          o.stopBest[noisy] = rec.best;
        }
        if (asks >= 3 && o.inputsToConfident[noisy] >= 0) break;
        if (rec.askNext.empty() || !inRange(rec.askNext.front().measurement)) break;
        const std::string next = rec.askNext.front().measurement;
        asking.entered[next] = entry(next);
      }
      if (o.inputsToConfident[noisy] < 0) o.stopBest[noisy] = lastBest;
      for (int set = 2; set < kSets; ++set)  // a sequence that ran out of questions keeps its last
        if (o.probability[noisy][set].empty()) {
          o.probability[noisy][set] = o.probability[noisy][set - 1];
          o.best[noisy][set] = o.best[noisy][set - 1];
          o.runner[noisy][set] = o.runner[noisy][set - 1];
        }
      SizeRequest withPrimary = base;
      withPrimary.entered[primary] = entry(primary);
      withPrimary.askNext = false;
      Result<Recommendation> p = recommendSize(*in_.model, chart, withPrimary);
      if (!p.isOk()) return o;
      record(o, noisy, 1, p.value());
      o.lookup[noisy] = lookup(entry(primary));
      base.askNext = false;
      o.lookupTwo[noisy] = lookup(predicted(base, primary));
      o.pointTwo[noisy] = pointBest(base);
      o.pointPrimary[noisy] = pointBest(withPrimary);
    }
    o.valid = true;
    return o;
  }

 private:
  bool inRange(const std::string& name) const {
    const int i = in_.model->index(name);
    auto it = s_.values.find(name);
    if (i < 0 || it == s_.values.end()) return false;
    const SizingMeasurement& m = in_.model->measurements()[static_cast<std::size_t>(i)];
    return it->second >= m.min && it->second <= m.max;
  }

  double entry(const std::string& name) const {
    const double value = s_.values.at(name);
    if (!noisy_) return value;
    const int i = in_.model->index(name);
    const SizingMeasurement& m = in_.model->measurements()[static_cast<std::size_t>(i)];
    return std::clamp(value + m.entrySd * noiseDraw(s_.row, i), m.min, m.max);
  }

  static double probabilityOfBest(const Recommendation& r) {
    return r.sizes[static_cast<std::size_t>(r.best)].probability;
  }

  static void record(Outcome& o, int noisy, int set, const Recommendation& r) {
    o.probability[noisy][set].clear();
    for (const SizeFit& s : r.sizes) o.probability[noisy][set].push_back(s.probability);
    o.best[noisy][set] = r.best;
    o.runner[noisy][set] = r.runnerUp;
  }

  // The shop's lookup: the size whose primary interval holds the value (the nearest at the ends).
  int lookup(double value) const {
    const auto p = static_cast<std::size_t>(in_.chart.primary);
    const auto& sizes = in_.chart.sizes;
    for (std::size_t s = 0; s < sizes.size(); ++s) {
      const BodyInterval& v = sizes[s].body[p];
      if ((!v.lo || value >= *v.lo) && (!v.hi || value < *v.hi)) return static_cast<int>(s);
    }
    return value < *sizes.front().body[p].lo ? 0 : static_cast<int>(sizes.size() - 1);
  }

  // The posterior mean of one measurement.
  double predicted(const SizeRequest& request, const std::string& name) const {
    Result<Recommendation> r = recommendSize(*in_.model, in_.chart, request);
    return r.isOk() ? r.value().posteriorMean[in_.model->index(name)] : 0;
  }

  // The best size at the posterior mean of the chart's dimensions, its spread ignored.
  int pointBest(const SizeRequest& request) const {
    Result<Recommendation> r = recommendSize(*in_.model, in_.chart, request);
    if (!r.isOk()) return -1;
    SizeRequest point;
    point.entrySdOverride = 0;
    point.askNext = false;
    for (const ChartDimension& d : in_.chart.dimensions)
      point.entered[d.measurement] = r.value().posteriorMean[in_.model->index(d.measurement)];
    Result<Recommendation> at = recommendSize(*in_.model, in_.chart, point);
    return at.isOk() ? at.value().best : -1;
  }

  const ChartInput& in_;
  const Subject& s_;
  bool noisy_ = false;
};

double share(std::size_t count, std::size_t n) {
  return n == 0 ? 0 : static_cast<double>(count) / static_cast<double>(n);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

SetResult summarise(const std::vector<Outcome>& outcomes, int noisy, int set) {
  SetResult r;
  r.inputs = kSetNames[set];
  r.noisy = noisy == 1;
  r.binCount.assign(kBins, 0);
  r.binStated.assign(kBins, 0);
  r.binObserved.assign(kBins, 0);
  std::size_t top1 = 0, top2 = 0, within = 0, above = 0;
  std::vector<double> stated;
  for (const Outcome& o : outcomes) {
    const int best = o.best[noisy][set], runner = o.runner[noisy][set];
    const std::vector<double>& p = o.probability[noisy][set];
    ++r.n;
    top1 += best == o.truth;
    top2 += best == o.truth || runner == o.truth;
    within += std::abs(best - o.truth) <= 1;
    const double pb = p[static_cast<std::size_t>(best)];
    stated.push_back(pb);
    above += pb >= kConfident;
    const int bin = std::min(kBins - 1, static_cast<int>(pb * kBins));
    ++r.binCount[static_cast<std::size_t>(bin)];
    r.binStated[static_cast<std::size_t>(bin)] += pb;
    r.binObserved[static_cast<std::size_t>(bin)] += best == o.truth ? 1 : 0;
    for (std::size_t s = 0; s < p.size(); ++s) {
      const double y = static_cast<int>(s) == o.truth ? 1 : 0;
      r.brier += (p[s] - y) * (p[s] - y);
    }
  }
  r.top1 = share(top1, r.n);
  r.top2 = share(top2, r.n);
  r.withinOne = share(within, r.n);
  r.shareAbove80 = share(above, r.n);
  r.medianTopProbability = median(stated);
  r.brier = r.n ? r.brier / static_cast<double>(r.n) : 0;
  for (int b = 0; b < kBins; ++b) {
    const auto i = static_cast<std::size_t>(b);
    if (!r.binCount[i]) continue;
    r.binStated[i] /= static_cast<double>(r.binCount[i]);
    r.binObserved[i] /= static_cast<double>(r.binCount[i]);
    r.ece += share(r.binCount[i], r.n) * std::fabs(r.binStated[i] - r.binObserved[i]);
  }
  return r;
}

ChartResult summariseChart(const ChartInput& in, const std::vector<Outcome>& all) {
  ChartResult c;
  c.file = in.file;
  c.name = in.chart.name;
  for (const ChartSize& s : in.chart.sizes) c.labels.push_back(s.label);
  c.truthCounts.assign(c.labels.size(), 0);
  std::vector<Outcome> outcomes;
  for (const Outcome& o : all) {
    if (!o.valid) {
      ++c.skipped;
      continue;
    }
    outcomes.push_back(o);
    ++c.truthCounts[static_cast<std::size_t>(o.truth)];
  }
  c.subjects = outcomes.size();
  for (int noisy = 0; noisy < 2; ++noisy)
    for (int set = 0; set < kSets; ++set) c.sets.push_back(summarise(outcomes, noisy, set));
  auto top1 = [&](auto pick) {
    std::size_t hits = 0;
    for (const Outcome& o : outcomes) hits += pick(o) == o.truth;
    return share(hits, outcomes.size());
  };
  c.lookupExact = top1([](const Outcome& o) { return o.lookup[0]; });
  c.lookupNoisy = top1([](const Outcome& o) { return o.lookup[1]; });
  c.lookupTwoExact = top1([](const Outcome& o) { return o.lookupTwo[0]; });
  c.lookupTwoNoisy = top1([](const Outcome& o) { return o.lookupTwo[1]; });
  c.pointTwoExact = top1([](const Outcome& o) { return o.pointTwo[0]; });
  c.pointTwoNoisy = top1([](const Outcome& o) { return o.pointTwo[1]; });
  c.pointPrimaryExact = top1([](const Outcome& o) { return o.pointPrimary[0]; });
  c.pointPrimaryNoisy = top1([](const Outcome& o) { return o.pointPrimary[1]; });
  for (int noisy = 0; noisy < 2; ++noisy) {
    std::vector<double> inputs;
    std::size_t reached = 0;
    for (const Outcome& o : outcomes) {
      const int n = o.inputsToConfident[noisy];
      inputs.push_back(n < 0 ? 1e9 : n);
      reached += n >= 0;
    }
    const double m = median(inputs);
    (noisy ? c.medianInputsNoisy : c.medianInputsExact) = m >= 1e9 ? -1 : m;
    (noisy ? c.reachedNoisy : c.reachedExact) = share(reached, outcomes.size());
    const double stop = top1([noisy](const Outcome& o) { return o.stopBest[noisy]; });
    (noisy ? c.stopTop1Noisy : c.stopTop1Exact) = stop;
  }
  return c;
}

std::string pct(double v) {
  char b[16];
  std::snprintf(b, sizeof b, "%.1f %%", 100 * v);
  return b;
}
std::string fixed(double v, int digits) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

Result<std::vector<ChartResult>> evaluateSizing(const std::vector<ChartInput>& charts,
                                                const EvalOptions& options) {
  std::vector<ChartResult> results;
  for (const ChartInput& in : charts) {
    std::vector<const Subject*> subjects;
    for (const Subject& s : *in.subjects) subjects.push_back(&s);
    if (options.maxSubjects && subjects.size() > options.maxSubjects)
      subjects.resize(options.maxSubjects);
    std::vector<Outcome> outcomes(subjects.size());
    std::atomic<std::size_t> next{0};
    auto work = [&] {
      for (std::size_t i; (i = next++) < subjects.size();)
        outcomes[i] = SubjectRun(in, *subjects[i]).run();
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < std::max(1, options.threads); ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
    results.push_back(summariseChart(in, outcomes));
  }
  return results;
}

std::string sizingReportMarkdown(const std::vector<ChartResult>& results) {
  std::ostringstream md;
  md << "# Evaluation of size recommendation\n\n"
        "Written by `bodyfit eval-sizing` (tools/sizing/sizing_eval.h); the JSON twin holds every "
        "figure. Subjects: the odd rows of the ANSUR II files, which no ANSUR-built chart saw. "
        "Truth: the size the engine names from the subject's own chart measurements entered "
        "exactly. *Noisy*: every entry carries Gaussian noise at its stated entry SD (stature "
        "17 mm, body mass 2 kg, girths 15 mm; fixed seed). Ask-next answers are the subject's own "
        "values. Exact runs tell the engine the entries "
        "are exact (entry SD 0). ECE: expected calibration error of the stated P(best) in ten "
        "equal bins; Brier: multi-class, summed over sizes. Baselines (same subjects): the chart "
        "lookup on the primary alone — the predicted primary for {stature, body_mass}, the "
        "entered one with it — and the best size at the posterior mean without its "
        "uncertainty.\n\n";
  md << "## Headline\n\n"
        "| chart | subjects | inputs | top-1 | top-2 | within one | median P(best) | "
        "P(best) ≥ 0.8 | ECE | Brier | lookup on primary | point prediction |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const ChartResult& c : results)
    for (const SetResult& s : c.sets) {
      std::string lookup = "", point = "";
      if (s.inputs == std::string(kSetNames[1]))
        lookup = pct(s.noisy ? c.lookupNoisy : c.lookupExact),
        point = pct(s.noisy ? c.pointPrimaryNoisy : c.pointPrimaryExact);
      if (s.inputs == std::string(kSetNames[0]))
        lookup = pct(s.noisy ? c.lookupTwoNoisy : c.lookupTwoExact),
        point = pct(s.noisy ? c.pointTwoNoisy : c.pointTwoExact);
      md << "| " << c.file << " | " << c.subjects << " | " << s.inputs
         << (s.noisy ? " (noisy)" : "") << " | " << pct(s.top1) << " | " << pct(s.top2) << " | "
         << pct(s.withinOne) << " | " << fixed(s.medianTopProbability, 3) << " | "
         << pct(s.shareAbove80) << " | " << fixed(s.ece, 3) << " | " << fixed(s.brier, 3) << " | "
         << lookup << " | " << point << " |\n";
    }
  md << "\n## Inputs until P(best) ≥ 0.8\n\nStarting from stature and body mass, the engine's "
        "first ask-next is answered until it states P(best) ≥ 0.8 (at most 5 questions). The "
        "count includes stature and body mass.\n\n"
        "| chart | median inputs (exact) | reached | top-1 at stop | median inputs (noisy) | "
        "reached | top-1 at stop |\n| --- | --- | --- | --- | --- | --- | --- |\n";
  auto medianText = [](double m) { return m < 0 ? std::string("not reached") : fixed(m, 1); };
  for (const ChartResult& c : results)
    md << "| " << c.file << " | " << medianText(c.medianInputsExact) << " | " << pct(c.reachedExact)
       << " | " << pct(c.stopTop1Exact) << " | " << medianText(c.medianInputsNoisy) << " | "
       << pct(c.reachedNoisy) << " | " << pct(c.stopTop1Noisy) << " |\n";
  for (const ChartResult& c : results) {
    md << "\n## " << c.file << ": " << c.name << "\n\n" << c.subjects << " subjects";
    if (c.skipped)
      md << " (" << c.skipped
         << " skipped: a needed measurement missing or outside its plausible range)";
    md << ". Truth sizes: ";
    for (std::size_t s = 0; s < c.labels.size(); ++s)
      md << (s ? ", " : "") << c.labels[s] << " " << c.truthCounts[s];
    md << ".\n\nCalibration (stated P(best) in deciles → observed share correct, count):\n\n"
          "| inputs | 0–0.1 | 0.1–0.2 | 0.2–0.3 | 0.3–0.4 | 0.4–0.5 | 0.5–0.6 | 0.6–0.7 | "
          "0.7–0.8 | 0.8–0.9 | 0.9–1 |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | "
          "--- | --- |\n";
    for (const SetResult& s : c.sets) {
      md << "| " << s.inputs << (s.noisy ? " (noisy)" : "");
      for (int b = 0; b < kBins; ++b) {
        const auto i = static_cast<std::size_t>(b);
        md << " | ";
        if (s.binCount[i])
          md << fixed(s.binStated[i], 2) << " → " << fixed(s.binObserved[i], 2) << " ("
             << s.binCount[i] << ")";
      }
      md << " |\n";
    }
  }
  return md.str();
}

std::string sizingReportJson(const std::vector<ChartResult>& results) {
  ordered_json out = ordered_json::array();
  for (const ChartResult& c : results) {
    ordered_json j;
    j["file"] = c.file;
    j["name"] = c.name;
    j["subjects"] = c.subjects;
    j["skipped"] = c.skipped;
    j["labels"] = c.labels;
    j["truth_counts"] = c.truthCounts;
    j["baselines"] = {{"lookup_predicted_primary_exact", c.lookupTwoExact},
                      {"lookup_predicted_primary_noisy", c.lookupTwoNoisy},
                      {"lookup_primary_exact", c.lookupExact},
                      {"lookup_primary_noisy", c.lookupNoisy},
                      {"point_two_exact", c.pointTwoExact},
                      {"point_two_noisy", c.pointTwoNoisy},
                      {"point_primary_exact", c.pointPrimaryExact},
                      {"point_primary_noisy", c.pointPrimaryNoisy}};
    j["inputs_to_confident"] = {
        {"median_exact", c.medianInputsExact},   {"reached_exact", c.reachedExact},
        {"top1_at_stop_exact", c.stopTop1Exact}, {"median_noisy", c.medianInputsNoisy},
        {"reached_noisy", c.reachedNoisy},       {"top1_at_stop_noisy", c.stopTop1Noisy}};
    ordered_json sets = ordered_json::array();
    for (const SetResult& s : c.sets)
      sets.push_back({{"inputs", s.inputs},
                      {"noisy", s.noisy},
                      {"n", s.n},
                      {"top1", s.top1},
                      {"top2", s.top2},
                      {"within_one", s.withinOne},
                      {"median_p_best", s.medianTopProbability},
                      {"share_p_best_ge_0_8", s.shareAbove80},
                      {"ece", s.ece},
                      {"brier", s.brier},
                      {"bin_count", s.binCount},
                      {"bin_stated", s.binStated},
                      {"bin_observed", s.binObserved}});
    j["sets"] = std::move(sets);
    out.push_back(std::move(j));
  }
  return out.dump(1) + "\n";
}

}  // namespace bodyfit::sizing_tools
