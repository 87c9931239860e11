// The measurement engine's speed on a 13,380-vertex body (goal: all 24 without gradients in
// ≤ 1 ms). Run with --benchmark_repetitions=N to get medians; ./dev bench does.
#include <benchmark/benchmark.h>

#include "bodyfit/halfedge.h"
#include "bodyfit/measure.h"
#include "core/basis_fixture.h"
#include "geometry/plane_cut.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

struct Setup {
  Mesh body;
  Measurer measurer;
};

const Setup& setup() {
  static const Setup s = [] {
    const BodyBasis& basis = testing::bodyBasis();
    auto set =
        MeasurementSet::fromJson(io::readTextFile(BODYFIT_DATA_DIR "/measurements.json").value());
    return Setup{basis.build({{"gender", 0.3}, {"weight", 0.6}}).value(),
                 Measurer::create(basis.templateMesh(), set.value()).value()};
  }();
  return s;
}

void BM_MeasureAll(benchmark::State& state) {
  const Setup& s = setup();
  for (auto _ : state) benchmark::DoNotOptimize(s.measurer.measure(s.body));
}
BENCHMARK(BM_MeasureAll)->Unit(benchmark::kMicrosecond);

void BM_MeasureAllWithGradients(benchmark::State& state) {
  const Setup& s = setup();
  for (auto _ : state) benchmark::DoNotOptimize(s.measurer.measureDetailed(s.body, true, false));
}
BENCHMARK(BM_MeasureAllWithGradients)->Unit(benchmark::kMicrosecond);

void BM_MeasureAllWithExplain(benchmark::State& state) {
  const Setup& s = setup();
  for (auto _ : state) benchmark::DoNotOptimize(s.measurer.measureDetailed(s.body, false, true));
}
BENCHMARK(BM_MeasureAllWithExplain)->Unit(benchmark::kMicrosecond);

// One horizontal cut through the waist: the unit cost of a girth.
void BM_CutWaist(benchmark::State& state) {
  const Setup& s = setup();
  static const HalfedgeMesh topology = HalfedgeMesh::build(s.body).value();
  geometry::Plane plane;
  plane.origin = {0, 1000, 0};
  for (auto _ : state) benchmark::DoNotOptimize(geometry::cutLoops(topology, s.body, plane));
}
BENCHMARK(BM_CutWaist)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace bodyfit

BENCHMARK_MAIN();
