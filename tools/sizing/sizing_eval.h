// `bodyfit eval-sizing`: how often the recommendation names the size a subject's own full
// measurements choose, how calibrated its stated probability is, and how it compares with the
// shop's table lookup and with point predictions — on the ANSUR II half no chart was built from.
//
// Truth: the engine's best size with the chart's dimensions entered exactly (the subject's own
// values). Input sets: {stature, body_mass}; + the primary; + 1, 2 and 3 ask-next answers (each
// the engine's first ask-next, answered with the subject's value). Each set with exact entries and
// with noisy ones (Gaussian noise at each measurement's stated entry SD, fixed seed). Baselines on
// the same subjects: the chart lookup on the primary alone (exact / noisy, against "+ primary"),
// and the best size at the posterior mean without its uncertainty.
#pragma once

#include <string>
#include <vector>

#include "bodyfit/sizing.h"
#include "sizing/ansur_charts.h"

namespace bodyfit::sizing_tools {

struct ChartInput {
  std::string file;  // shown in the report
  SizeChart chart;
  const SizingModel* model = nullptr;
  const std::vector<Subject>* subjects = nullptr;  // evaluation half of the chart's sex
};

struct EvalOptions {
  std::size_t maxSubjects = 0;  // 0 = all
  int threads = 2;
};

struct SetResult {
  std::string inputs;  // e.g. "stature, body_mass + primary"
  bool noisy = false;
  std::size_t n = 0;
  double top1 = 0, top2 = 0, withinOne = 0;
  double medianTopProbability = 0, shareAbove80 = 0;
  double ece = 0, brier = 0;
  // Calibration deciles of the stated P(best): count, mean stated, observed accuracy.
  std::vector<std::size_t> binCount;
  std::vector<double> binStated, binObserved;
};

struct ChartResult {
  std::string file, name;
  std::size_t subjects = 0, skipped = 0;
  std::vector<std::size_t> truthCounts;  // per size
  std::vector<std::string> labels;
  std::vector<SetResult> sets;
  // Baselines: top-1 of the lookup on the primary (entered: exact, noisy; predicted from
  // {stature, body_mass}: lookupTwo*), of the point prediction from
  // {stature, body_mass} and from {stature, body_mass, primary} (exact, noisy).
  double lookupExact = 0, lookupNoisy = 0, lookupTwoExact = 0, lookupTwoNoisy = 0;
  double pointTwoExact = 0, pointTwoNoisy = 0, pointPrimaryExact = 0, pointPrimaryNoisy = 0;
  // Inputs (including stature and body mass) until P(best) ≥ 0.8, asking the engine's ask-next
  // each time (at most 5 asks): median (−1 when over half never get there), share reached, and
  // top-1 where the asking stopped.
  double medianInputsExact = 0, medianInputsNoisy = 0;
  double reachedExact = 0, reachedNoisy = 0;
  double stopTop1Exact = 0, stopTop1Noisy = 0;
};

Result<std::vector<ChartResult>> evaluateSizing(const std::vector<ChartInput>& charts,
                                                const EvalOptions& options);

std::string sizingReportMarkdown(const std::vector<ChartResult>& results);
std::string sizingReportJson(const std::vector<ChartResult>& results);

}  // namespace bodyfit::sizing_tools
