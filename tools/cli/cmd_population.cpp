// `bodyfit population`: the ANSUR-matched training population of one sex (population.h).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli/commands.h"
#include "io/file_io.h"
#include "population/population.h"

namespace bodyfit::cli {

namespace {

using namespace bodyfit::population;

Status invalid(const std::string& what) { return Status(ErrorCode::kInvalidArgument, what); }

// The numeric options (--n ... --tighter-retry), defaults where absent.
Status readNumbers(const Args& args, PopulationOptions& options) {
  auto n = integerOption(args, "n", static_cast<long long>(options.n));
  auto seed = integerOption(args, "seed", static_cast<long long>(options.seed));
  auto threads = integerOption(args, "threads", options.threads);
  auto pilot = integerOption(args, "pilot", static_cast<long long>(options.pilot));
  auto restarts = integerOption(args, "restarts", options.restarts);
  auto redraws = integerOption(args, "redraws", options.redraws);
  auto iterations = integerOption(args, "max-iterations", options.maxIterations);
  auto check = integerOption(args, "check-intersections", options.checkIntersections ? 1 : 0);
  auto dropFlipped = integerOption(args, "drop-flipped", options.dropFlipped ? 1 : 0);
  auto prior = numberOption(args, "prior", options.priorWeight);
  auto accept = numberOption(args, "accept", options.acceptSd);
  auto contact = numberOption(args, "contact-depth", options.contactDepthMm);
  auto tighter = numberOption(args, "tighter-retry", options.tighterRetry);
  for (const Status* s :
       {&n.status(), &seed.status(), &threads.status(), &pilot.status(), &restarts.status(),
        &redraws.status(), &iterations.status(), &check.status(), &prior.status(), &accept.status(),
        &dropFlipped.status(), &contact.status(), &tighter.status()})
    BODYFIT_RETURN_IF_ERROR(*s);
  options.n = static_cast<std::size_t>(n.value());
  options.seed = static_cast<uint64_t>(seed.value());
  options.threads = static_cast<int>(threads.value());
  options.pilot = static_cast<std::size_t>(pilot.value());
  options.restarts = static_cast<int>(restarts.value());
  options.redraws = static_cast<int>(redraws.value());
  options.maxIterations = static_cast<int>(iterations.value());
  options.checkIntersections = check.value() != 0;
  options.dropFlipped = dropFlipped.value() != 0;
  options.contactDepthMm = contact.value();
  options.tighterRetry = tighter.value();
  options.priorWeight = prior.value();
  options.acceptSd = accept.value();
  return Status::ok();
}

Status readChoices(const Args& args, PopulationOptions& options) {
  const std::string solver = args.get("solver", "lm");
  if (solver != "lm" && solver != "lbfgsb") return invalid("--solver lm|lbfgsb");
  options.solver = solver == "lm" ? Solver::kLevenbergMarquardt : Solver::kLbfgsb;
  const std::string mass = args.get("mass", "fit");
  if (mass != "fit" && mass != "calibrate") return invalid("--mass fit|calibrate");
  options.mass = mass == "fit" ? MassMode::kFit : MassMode::kCalibrate;
  return Status::ok();
}

// The non-empty items of a comma-separated list.
std::vector<std::string> listItems(const std::string& list) {
  std::vector<std::string> items;
  for (std::size_t a = 0, b = 0; a < list.size(); a = b + 1) {
    b = std::min(list.find(',', a), list.size());
    if (b > a) items.push_back(list.substr(a, b - a));
  }
  return items;
}

// --bounds name=lo:hi,...
Status readBounds(const std::string& bounds, PopulationOptions& options) {
  for (std::size_t a = 0, b = 0; a < bounds.size(); a = b + 1) {
    b = std::min(bounds.find(',', a), bounds.size());
    const std::string item = bounds.substr(a, b - a);
    const std::size_t eq = item.find('='), colon = item.find(':', eq == std::string::npos ? 0 : eq);
    char* e1 = nullptr;
    char* e2 = nullptr;
    const double lo = eq == std::string::npos ? 0 : std::strtod(item.c_str() + eq + 1, &e1);
    const double hi = colon == std::string::npos ? 0 : std::strtod(item.c_str() + colon + 1, &e2);
    if (eq == std::string::npos || colon == std::string::npos || e1 != item.c_str() + colon ||
        *e2 != 0)
      return invalid("--bounds takes name=lo:hi[,...], got '" + item + "'");
    options.boundOverrides[item.substr(0, eq)] = {lo, hi};
  }
  return Status::ok();
}

// --unfitted (or "none"), --extra-sliders and --bounds.
Status readLists(const Args& args, PopulationOptions& options) {
  if (args.has("unfitted")) {
    options.unfitted.clear();
    for (const std::string& name : listItems(args.get("unfitted")))
      if (name != "none") options.unfitted.push_back(name);
  }
  for (const std::string& name : listItems(args.get("extra-sliders")))
    options.extraSliders.push_back(name);
  return readBounds(args.get("bounds"), options);
}

Result<PopulationOptions> populationOptions(const Args& args) {
  const std::string sex = args.get("sex");
  if (sex != "female" && sex != "male") return invalid("--sex female|male is required");
  if (!args.has("out")) return invalid("--out FILE is required");
  PopulationOptions options;
  BODYFIT_RETURN_IF_ERROR(readNumbers(args, options));
  BODYFIT_RETURN_IF_ERROR(readChoices(args, options));
  BODYFIT_RETURN_IF_ERROR(readLists(args, options));
  options.progress = [](std::size_t done, std::size_t total) {
    if (done % 100 == 0 || done == total) std::fprintf(stderr, "\r  %zu / %zu fits", done, total);
  };
  return options;
}

// Fit statistics over the kept bodies.
void printFits(const Population& p, const PopulationOptions& options, const std::string& out) {
  double iterationsSum = 0, evaluationsSum = 0, maxResidual = 0, rmsSum = 0;
  int iterationsMax = 0, restarted = 0;
  for (const PopulationBody& b : p.bodies) {
    iterationsSum += b.fit.iterations;
    iterationsMax = std::max(iterationsMax, b.fit.iterations);
    evaluationsSum += b.fit.evaluations;
    maxResidual = std::max(maxResidual, b.fit.maxResidualSd);
    rmsSum += b.fit.rmsResidualSd;
    restarted += b.fit.starts > 1;
  }
  const double k = std::max<double>(1.0, static_cast<double>(p.bodies.size()));
  std::printf("population %s: %s, %zu bodies kept of %zu candidates (seed %llu)\n", p.sex.c_str(),
              out.c_str(), p.bodies.size(), p.candidates, static_cast<unsigned long long>(p.seed));
  std::printf(
      "fits: %s, %zu sliders; per kept body %.1f iterations (max %d), %.1f evaluations, "
      "%d needed a restart; residual rms %.4f SD mean, max %.4f SD\n",
      options.solver == Solver::kLevenbergMarquardt ? "bounded LM" : "L-BFGS-B", p.sliders.size(),
      iterationsSum / k, iterationsMax, evaluationsSum / k, restarted, rmsSum / k, maxResidual);
}

// What was dropped and why, redraws and tighter retries.
void printDropped(const Population& p, const PopulationOptions& options) {
  std::vector<double> depths = p.midlineDepthsMm;
  std::sort(depths.begin(), depths.end());
  std::printf(
      "dropped: %zu failed fits (max |residual| >= %.3g SD after %d restarts), %zu "
      "self-intersecting. Fitted candidates with: crossing triangle pairs %zu (on one side of "
      "the midline %zu: dropped; in the natal cleft only %zu: kept), halves crossing the midline "
      "%zu (median %.2f mm, max %.2f mm; "
      "dropped beyond %.2g mm), arm vertices inside %zu (dropped), flipped triangles %zu (%s; "
      "%zu kept)\n",
      p.failedFits, options.acceptSd, options.restarts, p.selfIntersecting, p.intersectingBodies,
      p.sameSideBodies, p.cleftOnlyBodies, p.midlineBodies,
      depths.empty() ? 0.0 : depths[depths.size() / 2], depths.empty() ? 0.0 : depths.back(),
      options.contactDepthMm, p.armInsideBodies, p.flippedBodies,
      options.dropFlipped ? "dropped" : "counted, not dropped", p.keptWithFlips);
  std::printf("kept bodies that replace a dropped draw (up to %d redraws near it): %zu\n",
              options.redraws, p.keptRedraws);
  std::printf("retried within tighter bounds (x%.2g) after a self-intersection: %zu, kept %zu\n",
              options.tighterRetry, p.tightened, p.keptTightened);
  if (!p.failedResidualsSd.empty()) {
    std::vector<double> f = p.failedResidualsSd;
    std::sort(f.begin(), f.end());
    std::printf("failed fits' max |residual|: median %.3f SD, max %.3f SD\n", f[f.size() / 2],
                f.back());
  }
}

// Time, and the density calibration.
void printTiming(const Population& p, const PopulationOptions& options) {
  const double fits = static_cast<double>(p.candidates);
  std::printf(
      "time: %.1f s wall on %d threads (%.3f s CPU per fit, %.1f fits/s; "
      "self-intersection check %.1f ms per body)\n",
      p.totalSeconds, options.threads, p.fitSeconds / std::max(1.0, fits),
      fits / std::max(1e-9, p.totalSeconds),
      1000 * p.checkSeconds / std::max(1.0, fits - p.failedFits));
  std::printf(
      "density: %.2f kg/m^3 from %zu shape-only fits (%s); rho*V - mass: mean %+.3f kg, "
      "SD %.3f kg, max |.| %.3f kg\n",
      p.density.densityKgPerM3, p.density.bodies,
      options.mass == MassMode::kFit ? "pilot; mass then fitted" : "the population",
      p.density.meanResidualKg, p.density.sdResidualKg, p.density.maxAbsResidualKg);
}

// The population against ANSUR II: what was achieved, and what was drawn.
void printComparison(const Population& p, const AnsurStats& stats) {
  std::printf("\npopulation (achieved measurements) vs ANSUR II:\n%s",
              formatComparison(compare(p, stats)).c_str());
  const Comparison drawn = compare(p, stats, /*targets=*/true);
  std::printf(
      "the kept bodies' sampled targets vs ANSUR II (sampling and dropping alone): worst "
      "mean offset %.3f SD, SD ratio error %.1f %%, correlation %.3f (%s)\n",
      drawn.worstMeanOffsetSd, 100 * drawn.worstSdRatioError, drawn.worstCorrelation,
      drawn.worstPair.c_str());
}

}  // namespace

int runPopulation(const Args& args) {
  auto options = populationOptions(args);
  if (!options.isOk()) return fail(args.command, options.status());
  const std::string sex = args.get("sex");
  auto statsText = io::readTextFile(args.get("ansur-stats", "data/ansur2_stats.json"));
  if (!statsText.isOk()) return fail(args.command, statsText.status());
  auto stats = parseAnsurStats(statsText.value(), sex);
  if (!stats.isOk()) return fail(args.command, stats.status());
  auto basis = loadBasis(args);
  if (!basis.isOk()) return fail(args.command, basis.status());
  auto set = loadDefinitions(args);
  if (!set.isOk()) return fail(args.command, set.status());
  auto measurer = Measurer::create(basis.value().templateMesh(), set.value());
  if (!measurer.isOk()) return fail(args.command, measurer.status());

  auto pop = buildPopulation(basis.value(), measurer.value(), stats.value(), options.value());
  std::fprintf(stderr, "\n");
  if (!pop.isOk()) return fail(args.command, pop.status());
  const Population& p = pop.value();
  const std::string out = args.get("out");
  if (Status s = io::writeTextFile(out, toJson(p)); !s.isOk()) return fail(args.command, s);
  printFits(p, options.value(), out);
  printDropped(p, options.value());
  printTiming(p, options.value());
  printComparison(p, stats.value());
  return 0;
}

}  // namespace bodyfit::cli
