// An independent reference for the girth geometry, on 51 bodies (the default and 50 random slider
// settings; docs/toolchain.md §6). CGAL lives only in this one translation unit
// (it takes ~20 s to compile), never in the core.
//   LoopsAndHullPerimetersMatchCgal: on planes of our own choosing, every loop of cutLoops +
//     convexHull must match a polyline of CGAL's Polygon_mesh_slicer + CGAL::convex_hull_2. Loops
//     are paired by nearest centroid; their number, hull perimeters and polyline lengths must
//     agree.
//   MeasurementGirthsMatchCgal: every girth of data/measurements.json, as Measurer reports it, must
//     match CGAL's hull perimeter of the same body cut by the plane Measurer explains, with the
//     loop chosen and filtered the way the definition says (see compareGirthsOnBody for what CGAL
//     cannot reproduce, and which (body, girth) pairs are then left out).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_slicer.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/convex_hull_2.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bodyfit/halfedge.h"
#include "bodyfit/measure.h"
#include "core/basis_fixture.h"
#include "geometry/plane_cut.h"
#include "io/file_io.h"
#include "reference/cgal_mesh.h"

namespace bodyfit {
namespace {

using reference::CgalMesh;
using reference::Kernel;
using reference::toCgal;
using Polyline = std::vector<Kernel::Point_3>;
using Eigen::Vector2d;
using Eigen::Vector3d;

// The agreement asked of every loop, in millimetres.
constexpr double kToleranceMm = 0.01;

// Largest differences over everything this process compared, reported at exit.
struct Worst {
  double hull = 0, length = 0;
  std::size_t loops = 0, planes = 0;
};
Worst worst;

// Per girth of the measurement set (indexed like its definitions; empty names for non-girths):
// bodies measured, bodies compared with CGAL, the largest |ours − CGAL|, and how often the choice
// mattered: bodies where CGAL cut several loops, and where keep "left" removed CGAL points.
struct GirthWorst {
  std::string name, keep;
  std::size_t bodies = 0, compared = 0, severalLoops = 0, leftRemoved = 0;
  std::size_t cgalOpen = 0;  // planes where CGAL returned an open polyline (not compared)
  double difference = 0;
};
std::vector<GirthWorst> girthWorst;

class ReportWorst : public ::testing::Environment {
 public:
  void TearDown() override {
    if (worst.planes > 0)
      std::printf(
          "[ cgal     ] %zu planes, %zu loops: largest |hull perimeter difference| %.3g mm, "
          "largest |polyline length difference| %.3g mm\n",
          worst.planes, worst.loops, worst.hull, worst.length);
    for (const GirthWorst& g : girthWorst) {
      if (g.bodies == 0) continue;
      std::string left;
      if (g.keep == "left") left = ", x < 0 dropped on " + std::to_string(g.leftRemoved);
      std::printf(
          "[ cgal     ] %-24s keep %-5s compared on %2zu of %2zu bodies "
          "(%2zu with several loops%s; CGAL open %zu): largest |girth − CGAL| %.3g mm\n",
          g.name.c_str(), g.keep.c_str(), g.compared, g.bodies, g.severalLoops, left.c_str(),
          g.cgalOpen, g.difference);
    }
  }
};
const auto* const kReport = ::testing::AddGlobalTestEnvironment(new ReportWorst);

Vector3d toEigen(const Kernel::Point_3& p) { return {p.x(), p.y(), p.z()}; }

// The Surface_mesh straight from the Mesh arrays (the same float positions, widened to double).
// An orthonormal basis of the plane built here rather than with planeBasis, so the reference
// shares nothing with the code under test but the plane itself. Perimeters do not depend on it.
void referenceBasis(const Vector3d& n, Vector3d& u, Vector3d& v) {
  Vector3d axis = Vector3d::UnitX();
  if (std::fabs(n.y()) < std::fabs(n.x()) && std::fabs(n.y()) <= std::fabs(n.z())) {
    axis = Vector3d::UnitY();
  } else if (std::fabs(n.z()) < std::fabs(n.x())) {
    axis = Vector3d::UnitZ();
  }
  u = n.cross(axis).normalized();
  v = n.cross(u);
}

struct Curve {
  Vector3d centroid = Vector3d::Zero();
  double hull = 0;    // convex hull perimeter in the plane
  double length = 0;  // polyline length, closing segment included when closed
  std::size_t points = 0;
  bool closed = true;
};

// Perimeter of CGAL::convex_hull_2 of points on the plane with this normal, in referenceBasis.
double cgalHullPerimeter(const std::vector<Vector3d>& points, const Vector3d& normal) {
  Vector3d u, v;
  referenceBasis(normal, u, v);
  std::vector<Kernel::Point_2> flat;
  flat.reserve(points.size());
  for (const Vector3d& p : points) flat.emplace_back(p.dot(u), p.dot(v));
  std::vector<Kernel::Point_2> hull;
  CGAL::convex_hull_2(flat.begin(), flat.end(), std::back_inserter(hull));
  double perimeter = 0;
  for (std::size_t i = 0; hull.size() >= 2 && i < hull.size(); ++i)
    perimeter += std::sqrt(CGAL::squared_distance(hull[i], hull[(i + 1) % hull.size()]));
  return perimeter;
}

Curve fromCgal(Polyline polyline, const Vector3d& normal) {
  Curve curve;
  curve.closed = polyline.size() > 1 && polyline.front() == polyline.back();
  if (curve.closed) polyline.pop_back();
  curve.points = polyline.size();
  std::vector<Vector3d> points;
  for (std::size_t i = 0; i < polyline.size(); ++i) {
    points.push_back(toEigen(polyline[i]));
    curve.centroid += points.back();
    const std::size_t j = i + 1 < polyline.size() ? i + 1 : 0;
    if (j != 0 || curve.closed)
      curve.length += std::sqrt(CGAL::to_double(CGAL::squared_distance(polyline[i], polyline[j])));
  }
  curve.centroid /= static_cast<double>(polyline.size());
  curve.hull = cgalHullPerimeter(points, normal);
  return curve;
}

Curve fromOurs(const geometry::CutLoop& loop, const Vector3d& normal) {
  Curve curve;
  curve.closed = loop.closed;
  curve.points = loop.points.size();
  std::vector<Vector3d> points;
  for (const geometry::CutPoint& p : loop.points) {
    points.push_back(p.position);
    curve.centroid += p.position;
  }
  curve.centroid /= static_cast<double>(points.size());
  curve.length = geometry::closedPolylineLength(points);
  if (!loop.closed) curve.length -= (points.front() - points.back()).norm();
  Vector3d u, v;
  geometry::planeBasis(normal, u, v);
  std::vector<Vector2d> flat;
  for (const Vector3d& p : points) flat.emplace_back(p.dot(u), p.dot(v));
  std::vector<Vector3d> hull;
  for (uint32_t i : geometry::convexHull(flat)) hull.push_back(points[i]);
  curve.hull = hull.size() >= 2 ? geometry::closedPolylineLength(hull) : 0;
  return curve;
}

struct NamedPlane {
  std::string name;
  geometry::Plane plane;
};

// Vertices of the aligned template in the slab |y − y0| < 12 mm with x in (xMin, xMax): a ring
// around one limb, by index, so it follows that limb on every body.
std::vector<uint32_t> ring(const Mesh& templ, double y0, double xMin, double xMax) {
  std::vector<uint32_t> result;
  for (uint32_t v = 0; v < templ.vertexCount(); ++v) {
    const Vector3d p = templ.vertex(v);
    if (std::fabs(p.y() - y0) < 12 && p.x() > xMin && p.x() < xMax) result.push_back(v);
  }
  return result;
}

Vector3d mean(const Mesh& body, const std::vector<uint32_t>& vertices) {
  Vector3d sum = Vector3d::Zero();
  for (uint32_t v : vertices) sum += body.vertex(v);
  return sum / static_cast<double>(vertices.size());
}

// A limb axis from the mean of one vertex ring to the mean of another; the plane is normal to it
// half way along.
struct Limb {
  std::string name;
  std::vector<uint32_t> from, to;
};

const std::vector<Limb>& limbs() {
  static const std::vector<Limb> result = [] {
    const Mesh templ = testing::bodyBasis().alignedTemplate();
    const double h = boundingBox(templ).size().y();
    // Ring heights and sides read off the template (A pose: hands at ~0.58 h, x ≈ ±480 mm).
    std::vector<Limb> l = {
        {"thigh (+x)", ring(templ, 0.44 * h, 30, 250), ring(templ, 0.30 * h, 0, 250)},
        {"shank (-x)", ring(templ, 0.26 * h, -250, 0), ring(templ, 0.10 * h, -250, 0)},
        {"upper arm (+x)", ring(templ, 0.74 * h, 195, 400), ring(templ, 0.66 * h, 320, 450)},
        {"forearm (-x)", ring(templ, 0.66 * h, -450, -320), ring(templ, 0.62 * h, -480, -380)},
    };
    for (const Limb& limb : l) {
      EXPECT_GE(limb.from.size(), 8u) << limb.name;
      EXPECT_GE(limb.to.size(), 8u) << limb.name;
    }
    return l;
  }();
  return result;
}

std::vector<NamedPlane> planesFor(const Mesh& body) {
  std::vector<NamedPlane> planes;
  const double h = boundingBox(body).size().y();
  // Calf, knee, thigh, hips, waist, hands and fingers, chest with arms, shoulders, neck.
  for (double f : {0.15, 0.28, 0.40, 0.52, 0.58, 0.62, 0.70, 0.80, 0.86}) {
    geometry::Plane p;
    p.origin = Vector3d(0, f * h, 0);
    p.normal = Vector3d::UnitY();
    planes.push_back({"horizontal at " + std::to_string(f) + " h", p});
  }
  for (const Limb& limb : limbs()) {
    const Vector3d a = mean(body, limb.from), b = mean(body, limb.to);
    geometry::Plane p;
    p.origin = (a + b) / 2;
    p.normal = (b - a).normalized();
    planes.push_back({limb.name, p});
  }
  geometry::Plane tilted;
  tilted.origin = Vector3d(0, 0.6 * h, 0);
  tilted.normal = Vector3d(0.3, 1, 0.2).normalized();
  planes.push_back({"tilted torso", tilted});
  return planes;
}

using Slicer = CGAL::Polygon_mesh_slicer<CgalMesh, Kernel>;

std::vector<Polyline> slice(const Slicer& slicer, const Vector3d& origin, const Vector3d& normal) {
  std::vector<Polyline> polylines;
  slicer(Kernel::Plane_3(Kernel::Point_3(origin.x(), origin.y(), origin.z()),
                         Kernel::Vector_3(normal.x(), normal.y(), normal.z())),
         std::back_inserter(polylines));
  return polylines;
}

void compareOnBody(const Mesh& body, const std::string& what) {
  const Result<HalfedgeMesh> topology = HalfedgeMesh::build(body);
  ASSERT_TRUE(topology.isOk()) << topology.status().toString();
  const CgalMesh cgalMesh = toCgal(body);
  ASSERT_TRUE(CGAL::is_closed(cgalMesh));
  const Slicer slicer(cgalMesh);

  for (const NamedPlane& named : planesFor(body)) {
    SCOPED_TRACE(what + ", " + named.name);
    const geometry::Plane& plane = named.plane;
    std::vector<Curve> ours;
    for (const geometry::CutLoop& loop : geometry::cutLoops(topology.value(), body, plane))
      ours.push_back(fromOurs(loop, plane.normal));
    const std::vector<Polyline> polylines = slice(slicer, plane.origin, plane.normal);
    std::vector<Curve> theirs;
    for (const Polyline& polyline : polylines) theirs.push_back(fromCgal(polyline, plane.normal));

    ++worst.planes;
    ASSERT_EQ(ours.size(), theirs.size());
    ASSERT_FALSE(ours.empty());
    std::vector<bool> taken(theirs.size(), false);
    for (const Curve& mine : ours) {
      std::size_t best = theirs.size();
      double bestDistance = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j < theirs.size(); ++j) {
        const double d = (theirs[j].centroid - mine.centroid).norm();
        if (!taken[j] && d < bestDistance) best = j, bestDistance = d;
      }
      ASSERT_LT(best, theirs.size());
      taken[best] = true;
      const Curve& ref = theirs[best];
      EXPECT_LT(bestDistance, kToleranceMm) << "centroids";
      EXPECT_TRUE(mine.closed);
      EXPECT_EQ(mine.closed, ref.closed);
      EXPECT_EQ(mine.points, ref.points) << "a crossing per edge in both";
      // Guards against comparing two empty answers: a real loop has a hull, no longer than it.
      if (ref.points >= 3) {
        EXPECT_GT(ref.hull, 0);
      }
      EXPECT_LE(ref.hull, ref.length + 1e-9);
      const double hullDifference = std::fabs(mine.hull - ref.hull);
      const double lengthDifference = std::fabs(mine.length - ref.length);
      EXPECT_LE(hullDifference, kToleranceMm) << mine.hull << " vs CGAL " << ref.hull;
      EXPECT_LE(lengthDifference, kToleranceMm) << mine.length << " vs CGAL " << ref.length;
      worst.hull = std::max(worst.hull, hullDifference);
      worst.length = std::max(worst.length, lengthDifference);
      ++worst.loops;
    }
  }
}

const Measurer& measurer() {
  static const std::unique_ptr<Measurer> result = []() -> std::unique_ptr<Measurer> {
    const Result<std::string> text = io::readTextFile(BODYFIT_DATA_DIR "/measurements.json");
    if (!text.isOk()) {
      ADD_FAILURE() << text.status().toString();
      return nullptr;
    }
    Result<MeasurementSet> set = MeasurementSet::fromJson(text.value());
    if (!set.isOk()) {
      ADD_FAILURE() << set.status().toString();
      return nullptr;
    }
    Result<Measurer> made = Measurer::create(testing::bodyBasis().templateMesh(), set.value());
    if (!made.isOk()) {
      ADD_FAILURE() << made.status().toString();
      return nullptr;
    }
    return std::make_unique<Measurer>(std::move(made.value()));
  }();
  if (!result) {
    std::fprintf(stderr, "no Measurer for data/measurements.json\n");
    std::abort();
  }
  return *result;
}

const char* keepName(MeasurementDefinition::Keep keep) {
  switch (keep) {
    case MeasurementDefinition::Keep::kAll:
      return "all";
    case MeasurementDefinition::Keep::kTorso:
      return "torso";
    case MeasurementDefinition::Keep::kArm:
      return "arm";
    case MeasurementDefinition::Keep::kLeft:
      return "left";
  }
  return "?";
}

// Smallest distance from p to a point of the set.
double distanceToPoints(const std::vector<Vector3d>& points, const Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Vector3d& q : points) best = std::min(best, (q - p).norm());
  return best;
}

// Whether `hull` holds the hull points of our own unfiltered loop through hull.front() (the loop
// Measurer chose: its kept points are a subset of it), i.e. whether the keep filter left the hull
// unchanged. Uses only our code, so it does not presuppose agreement with CGAL.
bool hullIsOfUnfilteredLoop(const HalfedgeMesh& topology, const Mesh& body,
                            const geometry::Plane& plane, const std::vector<Vector3d>& hull) {
  std::vector<Vector3d> loop;
  double bestDistance = std::numeric_limits<double>::infinity();
  for (const geometry::CutLoop& l : geometry::cutLoops(topology, body, plane)) {
    if (l.points.size() < 3) continue;
    std::vector<Vector3d> points;
    for (const geometry::CutPoint& p : l.points) points.push_back(p.position);
    const double d = distanceToPoints(points, hull.front());
    if (d < bestDistance) bestDistance = d, loop = std::move(points);
  }
  EXPECT_LT(bestDistance, 1e-9) << "our hull point is not on our own loop";
  Vector3d u, v;
  geometry::planeBasis(plane.normal, u, v);
  std::vector<Vector2d> flat;
  for (const Vector3d& p : loop) flat.emplace_back(p.dot(u), p.dot(v));
  const std::vector<uint32_t> unfiltered = geometry::convexHull(flat);
  if (unfiltered.size() != hull.size()) return false;
  for (uint32_t i : unfiltered)
    if (distanceToPoints(hull, loop[i]) > 1e-9) return false;
  return true;
}

// Every girth Measurer reports on this body against CGAL: slice at the explained plane; all
// polylines (allLoops) or the one through our first hull point; the keep rule; convex_hull_2.
// keep "left" (x >= 0, all points when fewer than 3 are left, as measure.cpp does) depends on
// positions alone and is applied to CGAL's points. keep "torso" / "arm" drop / keep crossings of
// edges with an arm vertex, which CGAL's polylines do not carry: those girths are compared only on
// bodies where the filter did not change our hull, against CGAL's unfiltered loop.
void compareGirthsOnBody(const Mesh& body, const std::string& what) {
  const Measurer& m = measurer();
  const std::vector<MeasurementDefinition>& definitions = m.definitions().measurements;
  const Result<std::vector<MeasurementResult>> results = m.measureDetailed(body, false, true);
  ASSERT_TRUE(results.isOk()) << results.status().toString();
  const Result<HalfedgeMesh> topology = HalfedgeMesh::build(body);
  ASSERT_TRUE(topology.isOk()) << topology.status().toString();
  const CgalMesh cgalMesh = toCgal(body);
  ASSERT_TRUE(CGAL::is_closed(cgalMesh));
  const Slicer slicer(cgalMesh);
  girthWorst.resize(definitions.size());

  std::size_t girths = 0;
  for (std::size_t i = 0; i < definitions.size(); ++i) {
    const MeasurementDefinition& def = definitions[i];
    if (def.kind != MeasurementKind::kGirth) continue;
    ++girths;
    SCOPED_TRACE(what + ", " + def.name);
    const MeasurementResult& ours = results.value()[i];
    const std::vector<Vector3d>& hull = ours.explain.points;
    geometry::Plane plane;
    plane.origin = ours.explain.planeOrigin;
    plane.normal = ours.explain.planeNormal;
    ASSERT_GE(hull.size(), 3u);
    ASSERT_NEAR(plane.normal.norm(), 1, 1e-12);
    // The explain geometry is the measured one: its perimeter is the value.
    EXPECT_NEAR(geometry::closedPolylineLength(hull), ours.value, 1e-9);
    GirthWorst& stats = girthWorst[i];
    stats.name = def.name;
    stats.keep = keepName(def.keep);
    ++stats.bodies;

    // CGAL's closed polylines, closing duplicate dropped; those under 3 points dropped as
    // measure.cpp drops such loops.
    std::vector<std::vector<Vector3d>> loops;
    const std::vector<Polyline> polylines = slice(slicer, plane.origin, plane.normal);
    // On a closed mesh every slice is closed, but CGAL's slicer can return an open polyline where
    // the plane passes through a vertex of a crossing (seen once in 17 × 11 planes, on a random
    // body whose waist plane holds the navel vertex): such a plane is counted and not compared;
    // more than one per measurement fails below.
    bool open = false;
    for (const Polyline& polyline : polylines)
      open |= !(polyline.size() > 1 && polyline.front() == polyline.back());
    if (open) {
      EXPECT_LE(++stats.cgalOpen, 1u) << "CGAL returned open polylines again";
      continue;
    }
    for (const Polyline& polyline : polylines) {
      std::vector<Vector3d> points;
      for (std::size_t k = 0; k + 1 < polyline.size(); ++k) points.push_back(toEigen(polyline[k]));
      if (points.size() >= 3) loops.push_back(std::move(points));
    }
    ASSERT_FALSE(loops.empty());
    if (loops.size() > 1) ++stats.severalLoops;

    std::vector<Vector3d> points;
    if (def.allLoops) {
      for (const std::vector<Vector3d>& loop : loops)
        points.insert(points.end(), loop.begin(), loop.end());
    } else {
      std::size_t best = 0;
      double bestDistance = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j < loops.size(); ++j) {
        const double d = distanceToPoints(loops[j], hull.front());
        if (d < bestDistance) bestDistance = d, best = j;
      }
      ASSERT_LT(bestDistance, 1e-6) << "our first hull point is on no CGAL polyline";
      points = loops[best];
    }
    // Every hull point of ours is a crossing CGAL found too.
    for (const Vector3d& p : hull) EXPECT_LT(distanceToPoints(points, p), 1e-6);

    switch (def.keep) {
      case MeasurementDefinition::Keep::kAll:
        break;
      case MeasurementDefinition::Keep::kLeft: {
        std::vector<Vector3d> kept;
        for (const Vector3d& p : points)
          if (p.x() >= 0) kept.push_back(p);
        if (kept.size() < points.size()) ++stats.leftRemoved;
        if (kept.size() >= 3) points = std::move(kept);
        break;
      }
      case MeasurementDefinition::Keep::kTorso:
      case MeasurementDefinition::Keep::kArm:
        if (!hullIsOfUnfilteredLoop(topology.value(), body, plane, hull)) continue;
        break;
    }

    const double reference = cgalHullPerimeter(points, plane.normal);
    const double difference = std::fabs(ours.value - reference);
    EXPECT_LE(difference, kToleranceMm) << ours.value << " vs CGAL " << reference;
    stats.difference = std::max(stats.difference, difference);
    ++stats.compared;
  }
  EXPECT_GT(girths, 0u) << "no girths in data/measurements.json";
}

// Body 0 is the default body; 1 … 50 have random sliders with that seed. Three tests of 17 bodies
// each: under ctest every test is a process that loads the 40 MB basis, so one per body would
// spend a minute loading it. Bodies are built once per process and shared by both tests.
constexpr unsigned kBodies = 51, kBodiesPerTest = 17;

const Mesh& bodyFor(unsigned seed) {
  static std::vector<std::unique_ptr<Mesh>> built(kBodies);
  if (!built[seed]) {
    const BodyBasis& basis = testing::bodyBasis();
    const SliderValues sliders = seed == 0 ? SliderValues{} : testing::randomSliders(basis, seed);
    Result<Mesh> body = basis.build(sliders);
    EXPECT_TRUE(body.isOk()) << body.status().toString();
    built[seed] = std::make_unique<Mesh>(body.isOk() ? std::move(body.value()) : Mesh{});
  }
  return *built[seed];
}

class CgalGirth : public ::testing::TestWithParam<unsigned> {
 protected:
  template <typename Compare>
  void forEachBody(Compare compare) {
    for (unsigned seed = GetParam() * kBodiesPerTest;
         seed < std::min(kBodies, (GetParam() + 1) * kBodiesPerTest); ++seed) {
      const Mesh& body = bodyFor(seed);
      ASSERT_GT(body.vertexCount(), 0u) << "body " << seed << " was not built";
      compare(body, "body " + std::to_string(seed));
    }
  }
};

TEST_P(CgalGirth, LoopsAndHullPerimetersMatchCgal) { forEachBody(compareOnBody); }

TEST_P(CgalGirth, MeasurementGirthsMatchCgal) { forEachBody(compareGirthsOnBody); }

INSTANTIATE_TEST_SUITE_P(Bodies, CgalGirth,
                         ::testing::Range(0u, (kBodies + kBodiesPerTest - 1) / kBodiesPerTest));

}  // namespace
}  // namespace bodyfit
