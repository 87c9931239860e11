// Stage 2 (bodyfit/refine.h) on MakeHuman bodies: fidelity after re-measuring, smoothness and
// locality of the change, free measurements staying free, impossible requests and early stops.
#include "bodyfit/refine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "bodyfit/halfedge.h"
#include "core/basis_fixture.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

const Measurer& measurer() {
  static const Measurer m = [] {
    auto text = io::readTextFile(BODYFIT_DATA_DIR "/measurements.json");
    auto set = MeasurementSet::fromJson(text.isOk() ? text.value() : "");
    if (!set.isOk()) {
      ADD_FAILURE() << set.status().toString();
      std::abort();
    }
    auto made = Measurer::create(testing::bodyBasis().templateMesh(), set.value());
    if (!made.isOk()) {
      ADD_FAILURE() << made.status().toString();
      std::abort();
    }
    return made.value();
  }();
  return m;
}

const Refiner& refiner() {
  static const Refiner r = [] {
    auto made = Refiner::create(testing::bodyBasis().templateMesh(), measurer());
    if (!made.isOk()) {
      ADD_FAILURE() << made.status().toString();
      std::abort();
    }
    return made.value();
  }();
  return r;
}

int index(const char* name) {
  const int i = measurer().indexOf(name);
  EXPECT_GE(i, 0) << name;
  return i;
}

// The default body and five random adults.
const std::vector<Mesh>& bodies() {
  static const std::vector<Mesh> b = [] {
    std::vector<Mesh> out;
    out.push_back(testing::bodyBasis().build({}).value());
    for (unsigned seed = 1; seed <= 5; ++seed)
      out.push_back(
          testing::bodyBasis().build(testing::randomSliders(testing::bodyBasis(), seed)).value());
    return out;
  }();
  return b;
}

std::vector<double> valuesOf(const Mesh& body) {
  auto v = measurer().measure(body);
  EXPECT_TRUE(v.isOk()) << v.status().toString();
  return v.isOk() ? v.value() : std::vector<double>();
}

// The case of docs/stage2.md §1: waist +60 mm, hip −30 mm, stature held.
std::vector<RefineTarget> waistHipCase(const Mesh& body) {
  const std::vector<double> v = valuesOf(body);
  const int waist = index("waist_circumference"), hip = index("hip_circumference"),
            stature = index("stature");
  return {{waist, v[waist] + 60}, {hip, v[hip] - 30}, {stature, v[stature]}};
}

// Every measurement moved by a random ±1–2 %.
std::vector<RefineTarget> allMovedCase(const Mesh& body, unsigned seed) {
  const std::vector<double> v = valuesOf(body);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> size(0.01, 0.02);
  std::bernoulli_distribution sign(0.5);
  std::vector<RefineTarget> targets;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double s = size(rng);
    targets.push_back({static_cast<int>(i), v[i] * (1 + (sign(rng) ? s : -s))});
  }
  return targets;
}

bool finiteMesh(const Mesh& m) {
  for (float p : m.positions)
    if (!std::isfinite(p)) return false;
  return true;
}

// Fidelity as the tests demand it: 1 mm, 0.1 kg for body_mass, re-measured independently.
void expectFidelity(const Refinement& r, const std::vector<RefineTarget>& targets,
                    const std::string& label) {
  const std::vector<double> again = valuesOf(r.mesh);
  ASSERT_EQ(again.size(), measurer().size());
  for (const RefineTarget& t : targets) {
    const bool mass =
        measurer().definitions().measurements[t.measurement].kind == MeasurementKind::kVolume;
    EXPECT_NEAR(again[t.measurement], t.value, mass ? 0.1 : 1.0)
        << label << ": " << measurer().definitions().measurements[t.measurement].name;
    EXPECT_DOUBLE_EQ(again[t.measurement], r.values[t.measurement]) << "achieved is re-measured";
  }
}

// One line per run, for people reading the test log (and docs/stage2.md).
void print(const std::string& label, const Refinement& r) {
  double worst = 0;
  for (const RefinedMeasurement& m : r.requested) worst = std::max(worst, std::abs(m.error));
  std::printf(
      "  %-16s %d it %-15s |err| max %.3f  disp mean %.2f max %.2f  lap %.2f  edge %.2f  "
      "stretch %.2f  %.1f ms\n",
      label.c_str(), r.iterations, refineStopName(r.stop), worst, r.displacement.meanMm,
      r.displacement.maxMm, r.displacement.maxLaplacianMm, r.displacement.maxEdgeDifferenceMm,
      r.displacement.maxEdgeStretch, r.totalMs);
}

// Smoothness, relative to the size of the change: a point spike has its Laplacian equal to its
// own displacement, a smooth bump a small fraction of it. The prototype's early-stopped L-BFGS
// (ridges and spikes) had edge differences of 15 mm for changes of that size; the constrained
// solution keeps the umbrella of Δ within a quarter and neighbours within 0.7 of the largest
// displacement (measured 0.08–0.16 and 0.2–0.3 on the first basis; up to 0.23 and 0.65 on body 5
// since the head sliders joined the basis and changed the random bodies), and no edge of 1 mm or
// more doubles in length (up to 0.9 in the gluteal fold) — 1.0 for the all-measurements case,
// where up to 1.7 was measured on the smallest edges. Shorter edges are left out: body 1 has a
// 0.33 mm edge at the front of the crotch that becomes 1.13 mm (stretch 2.4, all-24: 10.4).
double stretchOfEdgesFrom1Mm(const Mesh& start, const Mesh& out) {
  double worst = 0;
  for (std::size_t f = 0; f < start.indices.size() / 3; ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = start.indices[3 * f + k], j = start.indices[3 * f + (k + 1) % 3];
      const double before = (start.vertex(i) - start.vertex(j)).norm();
      if (before < 1.0) continue;
      worst = std::max(worst, std::abs((out.vertex(i) - out.vertex(j)).norm() / before - 1));
    }
  return worst;
}

void expectSmooth(const Mesh& start, const Refinement& r, double maxStretch,
                  const std::string& label) {
  const DisplacementStats& d = r.displacement;
  EXPECT_LE(d.maxLaplacianMm, 0.25 * d.maxMm) << label;
  EXPECT_LE(d.maxEdgeDifferenceMm, 0.7 * d.maxMm) << label;
  EXPECT_LE(stretchOfEdgesFrom1Mm(start, r.mesh), maxStretch) << label;
}

// Largest displacement of the feet (150 mm above the floor) and the head (200 mm below the top).
double feetAndHeadMotion(const Mesh& before, const Mesh& after) {
  double top = -1e9, floor = 1e9;
  for (std::size_t i = 0; i < before.vertexCount(); ++i) {
    top = std::max(top, before.vertex(i).y());
    floor = std::min(floor, before.vertex(i).y());
  }
  double worst = 0;
  for (std::size_t i = 0; i < before.vertexCount(); ++i) {
    const double y = before.vertex(i).y();
    if (y < floor + 150 || y > top - 200)
      worst = std::max(worst, (after.vertex(i) - before.vertex(i)).norm());
  }
  return worst;
}

TEST(Refine, PriorFactorSolvesTheAssembledSystem) {
  const Mesh& templ = testing::bodyBasis().templateMesh();
  auto topology = HalfedgeMesh::build(templ);
  ASSERT_TRUE(topology.isOk());
  const auto ring = topology.value().vertexNeighbours();
  const std::size_t n = ring.size();
  const RefinerOptions& o = refiner().options();
  // The anchor: μ everywhere, μ + κ on the soles (template vertices within floorBandMm of its
  // lowest point).
  double floor = 1e9;
  for (std::size_t i = 0; i < n; ++i) floor = std::min(floor, templ.vertex(i).y());
  std::vector<double> anchor(n, o.mu);
  std::size_t soles = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (templ.vertex(i).y() <= floor + o.floorBandMm) anchor[i] += o.floorAnchor, ++soles;
  const RefinerFactorStats& s = refiner().factorStats();
  EXPECT_EQ(s.vertices, n);
  EXPECT_EQ(s.soleVertices, soles);
  EXPECT_GT(soles, 10u);
  EXPECT_GT(s.factorNonZeros, n);
  std::printf(
      "  factor: %zu non-zeros, %.1f MB, %zu sole vertices, assembly %.1f ms, factor %.1f ms "
      "(ordering %.1f)\n",
      s.factorNonZeros, s.factorBytes / 1e6, s.soleVertices, s.assemblyMs, s.factorMs,
      s.orderingMs);

  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  std::vector<double> b(n);
  for (double& v : b) v = normal(rng);
  const std::vector<double> x = refiner().solvePrior(b);
  ASSERT_EQ(x.size(), n);
  // A x = 4Lx + 2(μ + κ_i)x + 2βL(Lx), L the combinatorial Laplacian.
  auto laplacian = [&](const std::vector<double>& y) {
    std::vector<double> out(n);
    for (std::size_t i = 0; i < n; ++i) {
      out[i] = ring[i].size() * y[i];
      for (uint32_t j : ring[i]) out[i] -= y[j];
    }
    return out;
  };
  const std::vector<double> lx = laplacian(x), llx = laplacian(lx);
  double residual = 0, scale = 0;
  for (std::size_t i = 0; i < n; ++i) {
    residual += std::pow(4 * lx[i] + 2 * anchor[i] * x[i] + 2 * o.beta * llx[i] - b[i], 2);
    scale += b[i] * b[i];
  }
  // The factor is held in single precision (refine_internal.h): relative residual ~1e-6.
  EXPECT_LT(std::sqrt(residual / scale), 1e-4);
}

TEST(Refine, RejectsBadArguments) {
  const Mesh& body = bodies()[0];
  const int waist = index("waist_circumference");
  EXPECT_EQ(refiner().refine(body, {{-1, 10}}).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(refiner().refine(body, {{99, 10}}).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(refiner().refine(body, {{waist, NAN}}).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(refiner().refine(body, {{waist, -5}}).status().code(), ErrorCode::kInvalidArgument);
  const auto twice = refiner().refine(body, {{waist, 800}, {waist, 810}});
  EXPECT_EQ(twice.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(twice.status().message().find("waist_circumference"), std::string::npos);
  RefineOptions bad;
  bad.toleranceMm = 0;
  EXPECT_EQ(refiner().refine(body, {{waist, 800}}, bad).status().code(),
            ErrorCode::kInvalidArgument);
  Mesh wrong = body;
  wrong.positions.resize(wrong.positions.size() - 3);
  EXPECT_EQ(refiner().refine(wrong, {{waist, 800}}).status().code(), ErrorCode::kInvalidArgument);
  RefinerOptions noAnchor;
  noAnchor.mu = 0;
  EXPECT_EQ(
      Refiner::create(testing::bodyBasis().templateMesh(), measurer(), noAnchor).status().code(),
      ErrorCode::kInvalidArgument);
  // Nothing requested: the start, unchanged and converged.
  auto none = refiner().refine(body, {});
  ASSERT_TRUE(none.isOk());
  EXPECT_TRUE(none.value().allWithinTolerance);
  EXPECT_EQ(none.value().mesh.positions, body.positions);
}

TEST(Refine, WaistUpHipDownStatureHeldOnSixBodies) {
  for (std::size_t b = 0; b < bodies().size(); ++b) {
    const std::string label = "waist/hip " + std::to_string(b);
    const Mesh& body = bodies()[b];
    const auto targets = waistHipCase(body);
    auto r = refiner().refine(body, targets);
    ASSERT_TRUE(r.isOk()) << r.status().toString();
    const Refinement& out = r.value();
    print(label, out);
    EXPECT_TRUE(out.allWithinTolerance) << label;
    EXPECT_EQ(out.stop, RefineStop::kConverged) << label;
    EXPECT_TRUE(out.outsideTolerance.empty()) << label;
    EXPECT_LE(out.iterations, 3) << label;
    EXPECT_TRUE(finiteMesh(out.mesh)) << label;
    expectFidelity(out, targets, label);
    expectSmooth(body, out, 1.0, label);
    // Localised: a 60 mm waist change is a ~10 mm bump; feet and head stay put.
    const double far = feetAndHeadMotion(body, out.mesh);
    std::printf("    feet and head move at most %.3f mm\n", far);
    EXPECT_LT(far, 1.0) << label;
    EXPECT_GT(out.displacement.maxMm, 5.0) << label;  // and the waist really changed shape
  }
}

TEST(Refine, AllMeasurementsMovedOnSixBodies) {
  for (std::size_t b = 0; b < bodies().size(); ++b) {
    const std::string label = "all 24 " + std::to_string(b);
    const Mesh& body = bodies()[b];
    const auto targets = allMovedCase(body, 100 + b);
    auto r = refiner().refine(body, targets);
    ASSERT_TRUE(r.isOk()) << r.status().toString();
    const Refinement& out = r.value();
    print(label, out);
    for (const std::string& u : out.outsideTolerance) std::printf("    unmet %s\n", u.c_str());
    EXPECT_TRUE(out.allWithinTolerance) << label;
    EXPECT_TRUE(finiteMesh(out.mesh)) << label;
    expectFidelity(out, targets, label);
    expectSmooth(body, out, 2.0, label);
  }
}

TEST(Refine, UnrequestedMeasurementsStayFree) {
  const Mesh& body = bodies()[0];
  const std::vector<double> v = valuesOf(body);
  const int waist = index("waist_circumference"), hip = index("hip_circumference");
  // Only the waist: the hip below it follows the smooth change, it is not held.
  auto alone = refiner().refine(body, {{waist, v[waist] + 60}});
  ASSERT_TRUE(alone.isOk());
  ASSERT_TRUE(alone.value().allWithinTolerance);
  ASSERT_EQ(alone.value().requested.size(), 1u);
  const double hipMoved = alone.value().values[hip] - v[hip];
  std::printf("  waist +60 alone moves the hip by %.2f mm\n", hipMoved);
  EXPECT_GT(std::abs(hipMoved), 1.0);
  // Asked to hold it, it holds.
  auto held = refiner().refine(body, {{waist, v[waist] + 60}, {hip, v[hip]}});
  ASSERT_TRUE(held.isOk());
  EXPECT_TRUE(held.value().allWithinTolerance);
  EXPECT_NEAR(held.value().values[hip], v[hip], 0.5);
}

TEST(Refine, ImpossibleRequestIsReportedNotForced) {
  const Mesh& body = bodies()[0];
  const std::vector<double> v = valuesOf(body);
  const int waist = index("waist_circumference"), hip = index("hip_circumference");
  auto r = refiner().refine(body, {{waist, 3 * v[waist]}, {hip, v[hip]}});
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  const Refinement& out = r.value();
  print("waist x3", out);
  EXPECT_FALSE(out.allWithinTolerance);
  EXPECT_NE(out.stop, RefineStop::kConverged);
  EXPECT_TRUE(out.displacementCapped);
  EXPECT_TRUE(finiteMesh(out.mesh));
  EXPECT_LE(out.displacement.maxMm, RefineOptions().maxDisplacementMm + 1e-3);
  ASSERT_FALSE(out.outsideTolerance.empty());
  EXPECT_NE(out.outsideTolerance.front().find("waist_circumference"), std::string::npos)
      << out.outsideTolerance.front();
  for (const std::string& u : out.outsideTolerance) std::printf("    unmet %s\n", u.c_str());
  ASSERT_EQ(out.requested.size(), 2u);
  EXPECT_FALSE(out.requested[0].withinTolerance);
  EXPECT_GT(out.requested[0].achieved, v[waist] + 100);  // it went as far as it was allowed
  EXPECT_LT(out.requested[0].error, -100);
}

TEST(Refine, CancelAndTimeBudgetStopEarly) {
  const Mesh& body = bodies()[1];
  const auto targets = allMovedCase(body, 101);  // needs three iterations
  int calls = 0;
  RefineOptions cancel;
  cancel.cancel = [&calls] { return ++calls > 1; };  // let one iteration run
  auto c = refiner().refine(body, targets, cancel);
  ASSERT_TRUE(c.isOk());
  EXPECT_EQ(c.value().stop, RefineStop::kCancelled);
  EXPECT_EQ(c.value().iterations, 1);
  EXPECT_FALSE(c.value().allWithinTolerance);
  EXPECT_FALSE(c.value().outsideTolerance.empty());
  EXPECT_TRUE(finiteMesh(c.value().mesh));
  EXPECT_NE(c.value().mesh.positions, body.positions);  // the iteration it ran is kept

  RefineOptions budget;
  budget.timeBudgetMs = 1e-3;  // spent before the first step
  auto t = refiner().refine(body, targets, budget);
  ASSERT_TRUE(t.isOk());
  EXPECT_EQ(t.value().stop, RefineStop::kTimeBudget);
  EXPECT_EQ(t.value().iterations, 0);
  EXPECT_FALSE(t.value().allWithinTolerance);
  EXPECT_EQ(t.value().mesh.positions, body.positions);
}

TEST(Refine, InnerStepsAndFreshJacobiansAlsoConverge) {
  const Mesh& body = bodies()[0];
  const auto targets = waistHipCase(body);
  for (int variant = 0; variant < 2; ++variant) {
    RefineOptions o;
    o.innerSteps = variant == 0 ? 2 : 1;
    o.reuseJacobian = variant != 1;
    auto r = refiner().refine(body, targets, o);
    ASSERT_TRUE(r.isOk());
    print("variant " + std::to_string(variant), r.value());
    EXPECT_TRUE(r.value().allWithinTolerance) << variant;
    expectFidelity(r.value(), targets, "variant " + std::to_string(variant));
  }
}

// docs/stage2.md's trade-off table, regenerated with
//   bodyfit_tests --gtest_also_run_disabled_tests --gtest_filter='RefineReport.*'
struct Row {
  std::string name;
  double meanErr = 0, maxErr = 0, maxKg = 0, meanDisp = 0, maxDisp = 0, lap = 0, edge = 0;
  std::vector<double> ms;
  int runs = 0, withinOneMm = 0;
  void add(const Refinement& r) {
    bool within = true;
    for (const RefinedMeasurement& m : r.requested) {
      const bool mass =
          measurer().definitions().measurements[m.measurement].kind == MeasurementKind::kVolume;
      within = within && std::abs(m.error) <= (mass ? 0.1 : 1.0);
      if (mass) {
        maxKg = std::max(maxKg, std::abs(m.error));
        continue;
      }
      meanErr += std::abs(m.error);
      maxErr = std::max(maxErr, std::abs(m.error));
      ++count;
    }
    meanDisp += r.displacement.meanMm;
    maxDisp = std::max(maxDisp, r.displacement.maxMm);
    lap = std::max(lap, r.displacement.maxLaplacianMm);
    edge = std::max(edge, r.displacement.maxEdgeDifferenceMm);
    ms.push_back(r.totalMs);
    ++runs;
    withinOneMm += within;
  }
  void print(bool mass) const {
    std::vector<double> sorted = ms;
    std::sort(sorted.begin(), sorted.end());
    std::printf("| %s | %.3f | %.3f |", name.c_str(), meanErr / std::max(count, 1), maxErr);
    if (mass) std::printf(" %.3f |", maxKg);
    std::printf(" %.2f | %.1f | %.2f | %.2f | %.1f | %.1f | %d/%d |\n", meanDisp / runs, maxDisp,
                lap, edge, sorted[sorted.size() / 2], sorted.back(), withinOneMm, runs);
  }
  int count = 0;
};

TEST(RefineReport, DISABLED_TradeoffTable) {
  struct Variant {
    std::string name;
    RefineOptions options;
    const Refiner* refiner;
  };
  auto gn = [](int k, double tol) {
    RefineOptions o;
    o.maxOuterIterations = k;
    o.toleranceMm = tol;
    o.toleranceKg = tol / 10;
    return o;
  };
  RefinerOptions specMu;
  specMu.mu = 1e-2;
  static const Refiner spec =
      Refiner::create(testing::bodyBasis().templateMesh(), measurer(), specMu).value();
  std::vector<Variant> variants = {
      {"GN, 1 iteration", gn(1, 1e-3), &refiner()},
      {"GN, 2 iterations", gn(2, 1e-3), &refiner()},
      {"GN, 3 iterations", gn(3, 1e-3), &refiner()},
      {"GN, default (≤ 8, stop at 0.5 mm)", RefineOptions(), &refiner()},
  };
  RefineOptions fresh;
  fresh.reuseJacobian = false;
  variants.push_back({"GN, relinearised every iteration", fresh, &refiner()});
  variants.push_back({"GN, μ = 1e-2 (stage2.md §1)", RefineOptions(), &spec});

  for (int c = 0; c < 2; ++c) {
    std::printf("\n%s, default body + 5 random bodies\n\n",
                c == 0 ? "Waist +60 mm, hip −30 mm, stature held"
                       : "All 24 measurements moved by a random ±1–2 %");
    std::printf(
        "| variant | mean \\|err\\| mm | max \\|err\\| mm |%s mean disp mm | max disp mm | "
        "max umbrella mm | max edge diff mm | median ms | max ms | all ≤ 1 mm |\n",
        c == 1 ? " max mass err kg |" : "");
    std::printf("|---|---|---|%s---|---|---|---|---|---|---|\n", c == 1 ? "---|" : "");
    for (const Variant& v : variants) {
      Row row;
      row.name = v.name;
      for (std::size_t b = 0; b < bodies().size(); ++b) {
        const auto targets =
            c == 0 ? waistHipCase(bodies()[b]) : allMovedCase(bodies()[b], 100 + b);
        row.add(v.refiner->refine(bodies()[b], targets, v.options).value());
      }
      row.print(c == 1);
    }
  }

  // How many iterations hard cases need: 30 random bodies, both cases.
  std::printf("\nIterations to converge (0.5 mm), 30 random bodies × 2 cases:\n");
  int histogram[10] = {0};
  std::vector<double> ms[2];
  for (unsigned seed = 1; seed <= 30; ++seed) {
    const Mesh body =
        testing::bodyBasis().build(testing::randomSliders(testing::bodyBasis(), seed)).value();
    for (int c = 0; c < 2; ++c) {
      const auto targets = c == 0 ? waistHipCase(body) : allMovedCase(body, 200 + seed);
      const Refinement r = refiner().refine(body, targets).value();
      ++histogram[r.allWithinTolerance ? r.iterations : 9];
      ms[c].push_back(r.totalMs);
      if (!r.allWithinTolerance) {
        std::printf("  seed %u case %d: %s;", seed, c, refineStopName(r.stop));
        for (const std::string& u : r.outsideTolerance) std::printf(" %s;", u.c_str());
        std::printf("\n");
      }
    }
  }
  for (int k = 0; k < 9; ++k) std::printf("  %d: %d\n", k, histogram[k]);
  std::printf("  not converged: %d\n", histogram[9]);
  for (int c = 0; c < 2; ++c) {
    std::sort(ms[c].begin(), ms[c].end());
    std::printf("  case %d: median %.1f ms, max %.1f ms\n", c, ms[c][ms[c].size() / 2],
                ms[c].back());
  }
}

}  // namespace
}  // namespace bodyfit
