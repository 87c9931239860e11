// Stage 2 (bodyfit/refine.h) on the 13,380-vertex default body: the one-off factorisation of the
// prior, refinement with 3 and with all 24 measurements (goal: ≤ 25 ms natively for 24). Run with
// --benchmark_repetitions=N for medians.
#include <benchmark/benchmark.h>

#include <random>

#include "bodyfit/refine.h"
#include "core/basis_fixture.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

struct RefineSetup {
  Mesh body;
  Measurer measurer;
  Refiner refiner;
  std::vector<RefineTarget> three;  // waist +60 mm, hip −30 mm, stature held (docs/stage2.md §1)
  std::vector<RefineTarget> all;    // all 24 moved by a random ±1–2 %
};

const RefineSetup& setup() {
  static const RefineSetup s = [] {
    const BodyBasis& basis = testing::bodyBasis();
    auto set =
        MeasurementSet::fromJson(io::readTextFile(BODYFIT_DATA_DIR "/measurements.json").value());
    Measurer measurer = Measurer::create(basis.templateMesh(), set.value()).value();
    Refiner refiner = Refiner::create(basis.templateMesh(), measurer).value();
    Mesh body = basis.build({}).value();
    const std::vector<double> v = measurer.measure(body).value();
    const int waist = measurer.indexOf("waist_circumference");
    const int hip = measurer.indexOf("hip_circumference");
    const int stature = measurer.indexOf("stature");
    std::vector<RefineTarget> three = {
        {waist, v[waist] + 60}, {hip, v[hip] - 30}, {stature, v[stature]}};
    // The same draw as the tests' default-body case (refine_test.cpp, seed 100).
    std::mt19937 rng(100);
    std::uniform_real_distribution<double> size(0.01, 0.02);
    std::bernoulli_distribution sign(0.5);
    std::vector<RefineTarget> all;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double s = size(rng);
      all.push_back({static_cast<int>(i), v[i] * (1 + (sign(rng) ? s : -s))});
    }
    return RefineSetup{std::move(body), std::move(measurer), std::move(refiner), std::move(three),
                       std::move(all)};
  }();
  return s;
}

void report(benchmark::State& state, const Refinement& r) {
  state.counters["iterations"] = r.iterations;
  state.counters["converged"] = r.allWithinTolerance;
  double worst = 0;
  for (const RefinedMeasurement& m : r.requested) worst = std::max(worst, std::abs(m.error));
  state.counters["worst_error"] = worst;
}

void BM_RefineFactor(benchmark::State& state) {
  const RefineSetup& s = setup();
  for (auto _ : state) {
    auto r = Refiner::create(testing::bodyBasis().templateMesh(), s.measurer);
    benchmark::DoNotOptimize(r);
    state.counters["factor_MB"] = r.value().factorStats().factorBytes / 1e6;
  }
}
BENCHMARK(BM_RefineFactor)->Unit(benchmark::kMillisecond);

void refineWith(benchmark::State& state, const std::vector<RefineTarget>& targets,
                const RefineOptions& options) {
  const RefineSetup& s = setup();
  Refinement last;
  for (auto _ : state) {
    auto r = s.refiner.refine(s.body, targets, options);
    benchmark::DoNotOptimize(r);
    last = std::move(r).value();
  }
  report(state, last);
}

// The default options: constrained Gauss–Newton, tolerance 0.5 mm.
void BM_Refine3(benchmark::State& state) { refineWith(state, setup().three, {}); }
BENCHMARK(BM_Refine3)->Unit(benchmark::kMillisecond);

void BM_Refine24(benchmark::State& state) { refineWith(state, setup().all, {}); }
BENCHMARK(BM_Refine24)->Unit(benchmark::kMillisecond);

// Every iteration relinearised (no chord steps): what the chord saves.
void BM_Refine24FreshJacobian(benchmark::State& state) {
  RefineOptions o;
  o.reuseJacobian = false;
  refineWith(state, setup().all, o);
}
BENCHMARK(BM_Refine24FreshJacobian)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace bodyfit
