// Estimation (bodyfit/estimate.h) with the default female model: the linear prediction, stage 1,
// stage 2 on its own, the full pipeline with all 24 and with 5 measurements, measuring the
// result, and Estimator::create. Goals (issue 5): linear ≤ 1 ms, full with all 24 ≤ 25 ms.
// Run with --benchmark_repetitions=N for medians (./dev bench uses 9).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <random>

#include "bodyfit/estimate.h"
#include "bodyfit/refine.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

std::string modelPath() {
  if (const char* dir = std::getenv("BODYFIT_MODEL_DIR"))
    return std::string(dir) + "/female.bfmodel";
  return BODYFIT_DATA_DIR "/models/female.bfmodel";
}

struct EstimateSetup {
  ShapeModel model;
  Estimator estimator;
  Measurer measurer;
  Refiner refiner;
  MeasurementValues all, five;
  Mesh stage1;                        // the stage-1 body for `all` (stage 2's start)
  std::vector<RefineTarget> targets;  // `all` as refinement targets
};

const EstimateSetup& setup() {
  static const EstimateSetup s = [] {
    auto bytes = io::readFile(modelPath());
    if (!bytes.isOk()) {
      std::fprintf(stderr, "%s\n", bytes.status().toString().c_str());
      std::abort();
    }
    ShapeModel model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size()).value();
    Estimator estimator = Estimator::create(model).value();
    Measurer measurer = Measurer::create(model.meanMesh(), model.definitions()).value();
    Refiner refiner = Refiner::create(model.meanMesh(), measurer).value();
    // A body of the model one SD along its second component, every measurement moved by a
    // random ±1 % (deterministic): a request the model does not meet exactly.
    Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.components()));
    w[1] = std::sqrt(model.variances()[1]);
    const std::vector<double> v = measurer.measure(model.reconstruct(w)).value();
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> jitter(-0.01, 0.01);
    MeasurementValues all, five;
    const std::vector<std::string> names = model.measurementNames();
    std::vector<RefineTarget> targets;
    for (std::size_t i = 0; i < names.size(); ++i) {
      all[names[i]] = v[i] * (1 + jitter(rng));
      targets.push_back({static_cast<int>(i), all[names[i]]});
    }
    for (const char* n : {"stature", "body_mass", "chest_circumference", "waist_circumference",
                          "hip_circumference"})
      five[n] = all[n];
    EstimateOptions pca;
    pca.stages = EstimateStages::kPca;
    Mesh stage1 = estimator.estimate(all, pca).value().mesh;
    return EstimateSetup{std::move(model),   std::move(estimator), std::move(measurer),
                         std::move(refiner), std::move(all),       std::move(five),
                         std::move(stage1),  std::move(targets)};
  }();
  return s;
}

void report(benchmark::State& state, const Estimate& e) {
  state.counters["converged"] = e.converged;
  state.counters["pca_iterations"] = e.pcaIterations;
  state.counters["refine_iterations"] = e.refineIterations;
  double worst = 0;
  for (const auto& [name, target] : e.requested)
    if (name != "body_mass") worst = std::max(worst, std::abs(e.achieved.at(name) - target));
  state.counters["worst_error_mm"] = worst;
}

void run(benchmark::State& state, const MeasurementValues& values, EstimateStages stages) {
  const EstimateSetup& s = setup();
  EstimateOptions options;
  options.stages = stages;
  Estimate last;
  for (auto _ : state) {
    auto e = s.estimator.estimate(values, options);
    benchmark::DoNotOptimize(e);
    last = std::move(e.value());
  }
  report(state, last);
}

// The conditional Gaussian and the reconstruction (X = Aw + μ), plus measuring the result (every
// estimate reports its achieved values): linearMs is the first alone.
void BM_EstimateLinear24(benchmark::State& state) {
  run(state, setup().all, EstimateStages::kLinear);
}
void BM_EstimateLinear5(benchmark::State& state) {
  run(state, setup().five, EstimateStages::kLinear);
}
void BM_EstimatePca24(benchmark::State& state) { run(state, setup().all, EstimateStages::kPca); }
void BM_EstimateFull24(benchmark::State& state) { run(state, setup().all, EstimateStages::kFull); }
void BM_EstimateFull5(benchmark::State& state) { run(state, setup().five, EstimateStages::kFull); }

// The conditional Gaussian alone (what the linear stage costs before its body is built).
void BM_ConditionalGaussian24(benchmark::State& state) {
  const EstimateSetup& s = setup();
  std::vector<int> given;
  Eigen::VectorXd values(static_cast<Eigen::Index>(s.model.measurementCount()));
  for (std::size_t i = 0; i < s.model.measurementCount(); ++i) {
    given.push_back(static_cast<int>(i));
    values[static_cast<Eigen::Index>(i)] = s.targets[i].value;
  }
  for (auto _ : state) benchmark::DoNotOptimize(conditionOnMeasurements(s.model, given, values));
}

// Stage 2 on its own, from the stage-1 body, all 24 measurements.
void BM_EstimateStage2Only24(benchmark::State& state) {
  const EstimateSetup& s = setup();
  Refinement last;
  for (auto _ : state) {
    auto r = s.refiner.refine(s.stage1, s.targets);
    benchmark::DoNotOptimize(r);
    last = std::move(r.value());
  }
  state.counters["iterations"] = last.iterations;
  state.counters["converged"] = last.allWithinTolerance;
}

// Measuring the result: all 24 measurements on the output body (no gradients).
void BM_MeasureEstimate(benchmark::State& state) {
  const EstimateSetup& s = setup();
  for (auto _ : state) benchmark::DoNotOptimize(s.measurer.measure(s.stage1));
}

void BM_EstimatorCreate(benchmark::State& state) {
  const EstimateSetup& s = setup();
  for (auto _ : state) benchmark::DoNotOptimize(Estimator::create(s.model));
}

BENCHMARK(BM_ConditionalGaussian24)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EstimateLinear24)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimateLinear5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimatePca24)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimateStage2Only24)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimateFull24)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimateFull5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MeasureEstimate)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EstimatorCreate)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace bodyfit
