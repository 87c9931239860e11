// The measurement engine on the MakeHuman bodies: the committed definitions, landmarks staying in
// their anatomical regions, gradients against finite differences, errors, and closed forms.
#include "bodyfit/measure.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bodyfit/shortest_path.h"
#include "core/basis_fixture.h"
#include "core/test_meshes.h"
#include "io/file_io.h"
#include "landmarks/find_landmarks.h"

namespace bodyfit {
namespace {

using Eigen::Vector3d;

const MeasurementSet& definitions() {
  static const MeasurementSet set = [] {
    auto text = io::readTextFile(BODYFIT_DATA_DIR "/measurements.json");
    EXPECT_TRUE(text.isOk());
    auto parsed = MeasurementSet::fromJson(text.isOk() ? text.value() : "");
    EXPECT_TRUE(parsed.isOk()) << parsed.status().toString();
    return parsed.isOk() ? parsed.value() : MeasurementSet{};
  }();
  return set;
}

const Measurer& measurer() {
  static const Measurer m = [] {
    auto made = Measurer::create(testing::bodyBasis().templateMesh(), definitions());
    if (!made.isOk()) {
      ADD_FAILURE() << made.status().toString();
      std::abort();
    }
    return made.value();
  }();
  return m;
}

Mesh body(const SliderValues& values) {
  auto b = testing::bodyBasis().build(values);
  EXPECT_TRUE(b.isOk()) << b.status().toString();
  return b.value();
}

struct NamedBody {
  const char* name;
  SliderValues sliders;
};
const std::vector<NamedBody> kExtremes = {
    {"default", {}},
    {"short", {{"height", 0.0}}},
    {"tall", {{"height", 1.0}}},
    {"thin", {{"weight", 0.0}, {"muscle", 0.0}}},
    {"heavy", {{"weight", 1.0}, {"muscle", 0.0}}},
    {"female", {{"gender", 0.0}}},
    {"male", {{"gender", 1.0}}},
    {"heavy female", {{"gender", 0.0}, {"weight", 1.0}, {"muscle", 0.0}, {"breastsize", 1.0}}},
    {"old tall male", {{"gender", 1.0}, {"age", 1.0}, {"height", 1.0}}},
};

Vector3d landmark(const Mesh& m, const std::string& name) {
  for (const Landmark& l : definitions().landmarks)
    if (l.name == name) {
      Vector3d p = Vector3d::Zero();
      for (std::size_t k = 0; k < l.vertices.size(); ++k)
        p += l.weights[k] * m.vertex(l.vertices[k]);
      return p;
    }
  ADD_FAILURE() << "no landmark " << name;
  return Vector3d::Zero();
}

TEST(Measure, CommittedDefinitionsAreWhatTheLandmarkToolWrites) {
  auto fresh = landmarks::findDefinitions(testing::bodyBasis(), BODYFIT_MAKEHUMAN_DIR);
  ASSERT_TRUE(fresh.isOk()) << fresh.status().toString();
  auto text = io::readTextFile(BODYFIT_DATA_DIR "/measurements.json");
  ASSERT_TRUE(text.isOk());
  EXPECT_EQ(fresh.value().toJson(), text.value())
      << "data/measurements.json is stale: run bodyfit find-landmarks";
  auto again = MeasurementSet::fromJson(fresh.value().toJson());
  ASSERT_TRUE(again.isOk());
  EXPECT_EQ(again.value().toJson(), fresh.value().toJson());
}

TEST(Measure, TheCatalogueIsComplete) {
  const std::vector<std::string> names = {"stature",
                                          "cervicale_height",
                                          "waist_height",
                                          "crotch_height",
                                          "knee_height",
                                          "shoulder_breadth",
                                          "hip_breadth",
                                          "upper_arm_length",
                                          "forearm_length",
                                          "arm_length",
                                          "back_waist_length",
                                          "crotch_length",
                                          "head_circumference",
                                          "neck_circumference",
                                          "shoulder_circumference",
                                          "chest_circumference",
                                          "waist_circumference",
                                          "hip_circumference",
                                          "thigh_circumference",
                                          "calf_circumference",
                                          "ankle_circumference",
                                          "upper_arm_circumference",
                                          "wrist_circumference",
                                          "body_mass"};
  ASSERT_EQ(measurer().size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(definitions().measurements[i].name, names[i]);
    EXPECT_GT(definitions().measurements[i].allowanceMm, 0);
  }
}

// Height bands (fraction of stature) and side of every landmark, on the default body and on the
// corners of the macro sliders: a landmark that wanders off its region shows up here.
TEST(Measure, LandmarksStayInTheirAnatomicalRegions) {
  struct Region {
    const char* name;
    double lo, hi;
    int side;  // +1 left (x > 0), −1 right, 0 midline
  };
  const Region regions[] = {{"top_of_head", 0.999, 1.0, 0},    {"cervicale", 0.82, 0.88, 0},
                            {"navel", 0.55, 0.66, 0},          {"crotch", 0.42, 0.52, 0},
                            {"back_waist", 0.56, 0.67, 0},     {"neck_front", 0.82, 0.88, 0},
                            {"neck_back", 0.84, 0.92, 0},      {"head_back", 0.93, 0.975, 0},
                            {"head_front", 0.93, 0.975, 0},    {"nipple_l", 0.67, 0.77, 1},
                            {"buttock_l", 0.46, 0.57, 1},      {"hip_l", 0.45, 0.55, 1},
                            {"hip_r", 0.45, 0.55, -1},         {"acromion_l", 0.78, 0.85, 1},
                            {"acromion_r", 0.78, 0.85, -1},    {"radiale_l", 0.67, 0.72, 1},
                            {"stylion_l", 0.58, 0.65, 1},      {"upper_arm_mid_l", 0.72, 0.79, 1},
                            {"knee_l", 0.26, 0.31, 1},         {"knee_centre_l", 0.26, 0.31, 1},
                            {"thigh_centre_l", 0.34, 0.44, 1}, {"ankle_centre_l", 0.06, 0.09, 1},
                            {"calf_l", 0.17, 0.21, 1},         {"ankle_narrow_l", 0.07, 0.10, 1}};
  for (const NamedBody& nb : kExtremes) {
    const Mesh m = body(nb.sliders);
    const double stature = boundingBox(m).size().y();
    for (const Region& r : regions) {
      const Vector3d p = landmark(m, r.name);
      EXPECT_GE(p.y() / stature, r.lo) << r.name << " on the " << nb.name << " body";
      EXPECT_LE(p.y() / stature, r.hi) << r.name << " on the " << nb.name << " body";
      if (r.side == 0)
        EXPECT_NEAR(p.x(), 0, 1e-3) << r.name << " on the " << nb.name << " body";
      else
        EXPECT_GT(p.x() * r.side, 20) << r.name << " on the " << nb.name << " body";
    }
    // Along the arm: shoulder, elbow, wrist outwards and downwards.
    EXPECT_LT(landmark(m, "acromion_l").x(), landmark(m, "radiale_l").x()) << nb.name;
    EXPECT_LT(landmark(m, "radiale_l").x(), landmark(m, "stylion_l").x()) << nb.name;
    // The front and back landmarks face their way.
    EXPECT_GT(landmark(m, "navel").z(), landmark(m, "back_waist").z()) << nb.name;
    EXPECT_GT(landmark(m, "head_front").z(), landmark(m, "head_back").z()) << nb.name;
    EXPECT_GT(landmark(m, "neck_front").z(), landmark(m, "neck_back").z()) << nb.name;
  }
}

// Values are positive, finite, and girths keep their anatomical order on every extreme body —
// this catches a loop that fused with the wrong limb (docs/population.md §3, pitfall 1).
TEST(Measure, ValuesArePlausibleOnExtremeBodies) {
  for (const NamedBody& nb : kExtremes) {
    auto values = measurer().measure(body(nb.sliders));
    ASSERT_TRUE(values.isOk()) << nb.name << ": " << values.status().toString();
    auto v = [&](const char* name) { return values.value()[measurer().indexOf(name)]; };
    for (double x : values.value()) EXPECT_TRUE(std::isfinite(x) && x > 0) << nb.name;
    EXPECT_LT(v("wrist_circumference"), v("upper_arm_circumference")) << nb.name;
    EXPECT_LT(v("ankle_circumference"), v("calf_circumference")) << nb.name;
    EXPECT_LT(v("calf_circumference"), v("thigh_circumference")) << nb.name;
    EXPECT_LT(v("thigh_circumference"), 0.8 * v("hip_circumference")) << nb.name;
    EXPECT_LT(v("neck_circumference"), 0.6 * v("chest_circumference")) << nb.name;
    EXPECT_LT(v("upper_arm_circumference"), 0.45 * v("chest_circumference")) << nb.name;
    EXPECT_LT(v("chest_circumference"), v("shoulder_circumference") + 100) << nb.name;
    EXPECT_LT(v("crotch_height"), v("waist_height")) << nb.name;
    EXPECT_LT(v("waist_height"), v("cervicale_height")) << nb.name;
    EXPECT_LT(v("cervicale_height"), v("stature")) << nb.name;
    EXPECT_LT(v("knee_height"), v("crotch_height")) << nb.name;
    EXPECT_NEAR(v("upper_arm_length") + v("forearm_length"), v("arm_length"),
                0.15 * v("arm_length"))
        << nb.name;
  }
}

// The default body against the prototype's independently found values (docs/population.md §2) where
// the definitions agree: waist height 1017, chest 891, hip 909, biacromial 393, crotch height 783.
TEST(Measure, DefaultBodyMatchesThePrototypesFigures) {
  auto values = measurer().measure(body({}));
  ASSERT_TRUE(values.isOk());
  auto v = [&](const char* name) { return values.value()[measurer().indexOf(name)]; };
  EXPECT_NEAR(v("stature"), 1659.4, 1.0);
  EXPECT_NEAR(v("waist_height"), 1017, 1.0);
  EXPECT_NEAR(v("chest_circumference"), 891, 1.0);
  EXPECT_NEAR(v("hip_circumference"), 909, 1.0);
  EXPECT_NEAR(v("shoulder_breadth"), 393, 1.0);
  EXPECT_NEAR(v("crotch_height"), 783, 1.0);
  EXPECT_NEAR(v("body_mass"), 54.9, 0.2);  // 54.9 L at 1000 kg/m³
}

// Central differences with the step actually stored (positions are float).
double centralDifference(const std::function<double(const Mesh&)>& f, Mesh m, uint32_t v, int c,
                         double h) {
  const float original = m.positions[3 * v + c];
  m.positions[3 * v + c] = static_cast<float>(original + h);
  const double up = m.positions[3 * v + c];
  const double fUp = f(m);
  m.positions[3 * v + c] = static_cast<float>(original - h);
  const double down = m.positions[3 * v + c];
  const double fDown = f(m);
  return (fUp - fDown) / (up - down);
}

// Every measurement's analytic gradient against central finite differences on its largest
// entries and on random ones. Girths are compared with the frozen cut (t and hull held fixed),
// the function whose gradient the engine reports (docs/method.md §3); the others with the real
// function.
TEST(Measure, GradientsMatchFiniteDifferences) {
  const Mesh m = body({{"gender", 0.3}, {"weight", 0.6}});
  auto detailed = measurer().measureDetailed(m, true, false);
  ASSERT_TRUE(detailed.isOk());
  std::mt19937 rng(7);
  double worst = 0;
  uint32_t floorVertex = 0;
  for (uint32_t v = 0; v < m.vertexCount(); ++v)
    if (m.vertex(v).y() < m.vertex(floorVertex).y()) floorVertex = v;
  for (std::size_t i = 0; i < measurer().size(); ++i) {
    const MeasurementDefinition& def = definitions().measurements[i];
    const SparseGradient& g = detailed.value()[i].gradient;
    ASSERT_FALSE(g.vertices.empty()) << def.name;
    std::function<double(const Mesh&)> f;
    if (def.kind == MeasurementKind::kGirth)
      f = [&](const Mesh& x) { return measurer().frozenGirth(m, x, static_cast<int>(i)).value(); };
    else
      f = [&](const Mesh& x) { return measurer().measure(x).value()[i]; };
    double scale = 0;
    for (const Vector3d& d : g.d) scale = std::max(scale, d.cwiseAbs().maxCoeff());
    // The 4 largest entries and 4 random ones.
    std::vector<std::size_t> order(g.vertices.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return g.d[a].cwiseAbs().maxCoeff() > g.d[b].cwiseAbs().maxCoeff();
    });
    std::vector<std::size_t> picks(order.begin(),
                                   order.begin() + std::min<std::size_t>(4, order.size()));
    for (int k = 0; k < 4; ++k) picks.push_back(order[rng() % order.size()]);
    for (std::size_t k : picks)
      for (int c = 0; c < 3; ++c) {
        // Heights depend on the floor, min y, which two mirror-image sole vertices share: not
        // differentiable there (checked below instead).
        if (def.kind == MeasurementKind::kHeight && g.vertices[k] == floorVertex) continue;
        // 0.005 mm is ~80 float ulps at 1 m; the step actually stored is used, and f is exact
        // in double, so rounding stays ~1e-10 while truncation (h² / L²) stays below 1e-5.
        const double fd = centralDifference(f, m, g.vertices[k], c, 0.005);
        const double err = std::abs(fd - g.d[k][c]) / scale;
        worst = std::max(worst, err);
        EXPECT_LE(err, 1e-4) << def.name << " vertex " << g.vertices[k] << " axis " << c
                             << ": analytic " << g.d[k][c] << ", finite difference " << fd;
      }
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
  // Heights: +1 on the landmark's y, −1 on the floor vertex's y.
  const SparseGradient& stature = detailed.value()[measurer().indexOf("stature")].gradient;
  ASSERT_EQ(stature.vertices.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k)
    EXPECT_EQ(stature.d[k], Vector3d(0, stature.vertices[k] == floorVertex ? -1 : 1, 0));
}

TEST(Measure, ExplainGivesTheGeometryUsed) {
  const Mesh m = body({});
  auto detailed = measurer().measureDetailed(m, false, true);
  ASSERT_TRUE(detailed.isOk());
  for (std::size_t i = 0; i < measurer().size(); ++i) {
    const MeasurementDefinition& def = definitions().measurements[i];
    const MeasurementResult& r = detailed.value()[i];
    switch (def.kind) {
      case MeasurementKind::kGirth: {
        ASSERT_GE(r.explain.points.size(), 3u) << def.name;
        EXPECT_NEAR(r.explain.planeNormal.norm(), 1, 1e-12) << def.name;
        double perimeter = 0;
        for (std::size_t k = 0; k < r.explain.points.size(); ++k) {
          const Vector3d& p = r.explain.points[k];
          perimeter += (p - r.explain.points[(k + 1) % r.explain.points.size()]).norm();
          EXPECT_NEAR(r.explain.planeNormal.dot(p - r.explain.planeOrigin), 0, 1e-6) << def.name;
        }
        EXPECT_NEAR(perimeter, r.value, 1e-9) << def.name;
        break;
      }
      case MeasurementKind::kGeodesic: {
        double length = 0;
        for (std::size_t k = 0; k + 1 < r.explain.points.size(); ++k)
          length += (r.explain.points[k] - r.explain.points[k + 1]).norm();
        EXPECT_NEAR(length, r.value, 1e-9) << def.name;
        break;
      }
      case MeasurementKind::kHeight:
        ASSERT_EQ(r.explain.points.size(), 2u);
        EXPECT_NEAR(r.explain.points[0].y() - r.explain.points[1].y(), r.value, 1e-9);
        break;
      case MeasurementKind::kEuclidean:
        ASSERT_EQ(r.explain.points.size(), 2u);
        EXPECT_NEAR((r.explain.points[0] - r.explain.points[1]).norm(), r.value, 1e-9);
        break;
      case MeasurementKind::kVolume:
        EXPECT_TRUE(r.explain.points.empty());
        break;
    }
  }
}

TEST(Measure, BadBodiesAreTypedErrors) {
  Mesh m = body({});
  m.positions[3 * 100 + 1] = std::nanf("");
  auto nan = measurer().measure(m);
  ASSERT_FALSE(nan.isOk());
  EXPECT_EQ(nan.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(nan.status().message().find("vertex 100"), std::string::npos);

  auto other = measurer().measure(testing::box(1, 2, 3));
  ASSERT_FALSE(other.isOk());
  EXPECT_EQ(other.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(other.status().message().find("13380"), std::string::npos) << other.status().message();
  EXPECT_NE(other.status().message().find("26756"), std::string::npos) << other.status().message();
}

TEST(Measure, APlaneThatMissesTheBodyIsNoIntersectionNamingTheMeasurement) {
  MeasurementSet set = definitions();
  for (MeasurementDefinition& m : set.measurements)
    if (m.name == "waist_circumference") m.plane.offsetMm = 5000;  // 5 m above the navel
  auto made = Measurer::create(testing::bodyBasis().templateMesh(), set);
  ASSERT_TRUE(made.isOk());
  auto r = made.value().measure(body({}));
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), ErrorCode::kNoIntersection);
  EXPECT_NE(r.status().message().find("waist_circumference"), std::string::npos);
}

TEST(Measure, MalformedDefinitionsAreModelFormatErrors) {
  const std::string good = definitions().toJson();
  auto expectBad = [&](std::string text, const char* what) {
    auto r = MeasurementSet::fromJson(text);
    ASSERT_FALSE(r.isOk()) << what;
    EXPECT_EQ(r.status().code(), ErrorCode::kModelFormat) << what;
  };
  expectBad("", "empty");
  expectBad("[1, 2]", "not an object");
  std::string unknownLandmark = good;
  unknownLandmark.replace(unknownLandmark.find("\"landmark\": \"top_of_head\""), 25,
                          "\"landmark\": \"top_of_hat\"");
  expectBad(unknownLandmark, "unknown landmark");
  std::string kind = good;
  kind.replace(kind.find("\"kind\": \"height\""), 16, "\"kind\": \"weight\"");
  expectBad(kind, "unknown kind");
  std::string vertexCount = good;
  vertexCount.replace(vertexCount.find("\"vertex_count\": 13380"), 21, "\"vertex_count\": 100");
  expectBad(vertexCount, "vertex ids out of range");
  // arm_length's path holds edge points [a, b, t]: t outside [0, 1], a pair, a string.
  const std::size_t path = good.find("\"path\": [", good.find("\"name\": \"arm_length\""));
  ASSERT_NE(path, std::string::npos);
  for (const char* entry : {"[1, 2, 1.5], ", "[1, 2, -0.1], ", "[1, 2], ", "\"7\", "}) {
    std::string text = good;
    text.insert(path + 9, entry);
    expectBad(text, entry);
  }
  std::string outOfRange = good;
  outOfRange.insert(path + 9, "[1, 99999, 0.5], ");
  expectBad(outOfRange, "edge point vertex out of range");
  // 2^32 + 5 would wrap to vertex 5 if read as a 32-bit id.
  std::string wraps = good;
  wraps.insert(path + 9, "4294967301, ");
  expectBad(wraps, "vertex id beyond 32 bits");
  // The first landmark's vertex 881 written as 2^32 + 881, which wraps back to 881.
  std::string wrapsInLandmark = good;
  const std::size_t vertex = wrapsInLandmark.find("881", wrapsInLandmark.find("\"vertices\": ["));
  ASSERT_NE(vertex, std::string::npos);
  wrapsInLandmark.replace(vertex, 3, "4294968177");
  expectBad(wrapsInLandmark, "landmark vertex id beyond 32 bits");
}

// Closed forms on meshes nobody measured by hand: a cylinder's girth is its polygon perimeter,
// a box's height and volume are exact, a straight grid geodesic is its length.
TEST(Measure, ClosedFormShapes) {
  const int n = 64;
  const double r = 100, h = 300;
  const Mesh cyl = testing::cylinder(r, h, n);
  MeasurementSet set;
  set.vertexCount = static_cast<uint32_t>(cyl.vertexCount());
  // Landmarks: the lowest-index vertex at mid height is not guaranteed, so use the mean of all
  // vertices (the centre) for the plane and the reference.
  std::vector<uint32_t> all(cyl.vertexCount());
  for (uint32_t v = 0; v < all.size(); ++v) all[v] = v;
  set.landmarks.push_back({"centre", all, std::vector<double>(all.size(), 1.0 / all.size()), ""});
  uint32_t topVertex = 0;
  for (uint32_t v = 0; v < cyl.vertexCount(); ++v)
    if (cyl.vertex(v).y() > cyl.vertex(topVertex).y()) topVertex = v;
  set.landmarks.push_back({"top", {topVertex}, {1.0}, ""});
  MeasurementDefinition girth;
  girth.name = "girth", girth.kind = MeasurementKind::kGirth, girth.reference = "centre";
  girth.plane.origin = "centre";
  set.measurements.push_back(girth);
  MeasurementDefinition tilted = girth;
  tilted.name = "tilted";
  tilted.plane.tiltDegrees = 30;
  set.measurements.push_back(tilted);
  MeasurementDefinition height;
  height.name = "height", height.kind = MeasurementKind::kHeight, height.a = "top";
  set.measurements.push_back(height);
  MeasurementDefinition mass;
  mass.name = "mass", mass.kind = MeasurementKind::kVolume, mass.densityKgPerM3 = 1000;
  set.measurements.push_back(mass);
  auto made = Measurer::create(cyl, set);
  ASSERT_TRUE(made.isOk()) << made.status().toString();
  auto values = made.value().measure(cyl);
  ASSERT_TRUE(values.isOk()) << values.status().toString();
  const double polygon = 2 * n * r * std::sin(M_PI / n);
  EXPECT_NEAR(values.value()[0], polygon, 1e-4);
  EXPECT_NEAR(values.value()[0], 2 * M_PI * r, 2 * M_PI * r * (1 - std::cos(M_PI / n)) + 1e-3);
  // A 30° cut through a cylinder is an ellipse with semi-axes r and r / cos 30°; Ramanujan.
  const double a = r / std::cos(M_PI / 6), b = r;
  const double hh = std::pow((a - b) / (a + b), 2);
  const double ellipse = M_PI * (a + b) * (1 + 3 * hh / (10 + std::sqrt(4 - 3 * hh)));
  EXPECT_NEAR(values.value()[1], ellipse, ellipse * 2e-3);
  EXPECT_NEAR(values.value()[2], h, 1e-4);
  const double prism = n / 2.0 * r * r * std::sin(2 * M_PI / n) * h;
  EXPECT_NEAR(values.value()[3], prism * 1e-6, prism * 1e-6 * 1e-6);  // kg at 1000 kg/m³

  // A straight line on a flat grid: the shortest edge path is the line, of exact length.
  const Mesh grid = testing::openGrid(10, 6, 25.0);
  auto topo = HalfedgeMesh::build(grid);
  ASSERT_TRUE(topo.isOk());
  // From the corner with the lowest x and y to the far end of the same row.
  uint32_t from = 0, to = 0;
  for (uint32_t v = 0; v < grid.vertexCount(); ++v)
    if (grid.vertex(v).x() + grid.vertex(v).y() < grid.vertex(from).x() + grid.vertex(from).y())
      from = v;
  for (uint32_t v = 0; v < grid.vertexCount(); ++v)
    if (std::abs(grid.vertex(v).y() - grid.vertex(from).y()) < 1e-9 &&
        grid.vertex(v).x() > grid.vertex(to).x())
      to = v;
  auto path = shortestPath(topo.value(), grid, from, to);
  ASSERT_TRUE(path.isOk()) << path.status().toString();
  double length = 0;
  for (std::size_t k = 0; k + 1 < path.value().size(); ++k)
    length += (grid.vertex(path.value()[k]) - grid.vertex(path.value()[k + 1])).norm();
  EXPECT_NEAR(length, (grid.vertex(to) - grid.vertex(from)).norm(), 1e-9);
  EXPECT_GT(length, 0);
}

}  // namespace
}  // namespace bodyfit
