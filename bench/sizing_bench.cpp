// Size recommendation (bodyfit/sizing.h) from the shipped female sizing file and the women's-tops
// chart: one recommendation from {stature, body_mass} with and without ask-next, and with the
// primary entered. Goal (issue 15): a recommendation ≤ 1 ms. Medians: --benchmark_repetitions=9.
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "bodyfit/sizing.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

struct SizingSetup {
  SizingModel model;
  SizeChart chart;
};

const SizingSetup& setup() {
  static const SizingSetup s = [] {
    auto model = io::readTextFile(BODYFIT_DATA_DIR "/sizing/female.json");
    auto chart = io::readTextFile(BODYFIT_DATA_DIR "/size-charts/womens-tops.json");
    if (!model.isOk() || !chart.isOk()) std::abort();
    SizingModel m = SizingModel::fromJson(model.value()).value();
    SizeChart c = parseSizeChart(chart.value(), m).value();
    return SizingSetup{std::move(m), std::move(c)};
  }();
  return s;
}

void run(benchmark::State& state, SizeRequest request) {
  const SizingSetup& s = setup();
  for (auto _ : state) {
    Result<Recommendation> r = recommendSize(s.model, s.chart, request);
    benchmark::DoNotOptimize(r);
  }
}

void BM_RecommendHeightWeight(benchmark::State& state) {
  SizeRequest request;
  request.entered = {{"stature", 1640}, {"body_mass", 62}};
  request.askNext = state.range(0) != 0;
  run(state, request);
}
BENCHMARK(BM_RecommendHeightWeight)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_RecommendWithPrimary(benchmark::State& state) {
  SizeRequest request;
  request.entered = {{"stature", 1640}, {"body_mass", 62}, {"chest_circumference", 915}};
  request.askNext = state.range(0) != 0;
  run(state, request);
}
BENCHMARK(BM_RecommendWithPrimary)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_ParseChart(benchmark::State& state) {
  const std::string text =
      io::readTextFile(BODYFIT_DATA_DIR "/size-charts/womens-tops.json").value();
  for (auto _ : state) benchmark::DoNotOptimize(parseSizeChart(text, setup().model));
}
BENCHMARK(BM_ParseChart)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace bodyfit
