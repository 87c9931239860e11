// An independent reference for the girth geometry: on 51 bodies (the default and 50 random slider
// settings), every loop of cutLoops + convexHull must match a polyline of CGAL's
// Polygon_mesh_slicer + CGAL::convex_hull_2 (TOOLCHAIN.md, "An independent reference"). Loops are
// paired by nearest centroid; their number, hull perimeters and polyline lengths must agree.
// CGAL lives only in this one translation unit (it takes ~20 s to compile), never in the core.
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
#include <string>
#include <vector>

#include "bodyfit/halfedge.h"
#include "core/basis_fixture.h"
#include "geometry/plane_cut.h"

namespace bodyfit {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using CgalMesh = CGAL::Surface_mesh<Kernel::Point_3>;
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

class ReportWorst : public ::testing::Environment {
 public:
  void TearDown() override {
    std::printf(
        "[ cgal     ] %zu planes, %zu loops: largest |hull perimeter difference| %.3g mm, "
        "largest |polyline length difference| %.3g mm\n",
        worst.planes, worst.loops, worst.hull, worst.length);
  }
};
const auto* const kReport = ::testing::AddGlobalTestEnvironment(new ReportWorst);

Vector3d toEigen(const Kernel::Point_3& p) { return {p.x(), p.y(), p.z()}; }

// The Surface_mesh straight from the Mesh arrays (the same float positions, widened to double).
CgalMesh toCgal(const Mesh& mesh) {
  CgalMesh result;
  std::vector<CgalMesh::Vertex_index> vertices;
  vertices.reserve(mesh.vertexCount());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Vector3d p = mesh.vertex(v);
    vertices.push_back(result.add_vertex(Kernel::Point_3(p.x(), p.y(), p.z())));
  }
  for (std::size_t f = 0; f < mesh.triangleCount(); ++f) {
    const auto face =
        result.add_face(vertices[mesh.indices[3 * f]], vertices[mesh.indices[3 * f + 1]],
                        vertices[mesh.indices[3 * f + 2]]);
    EXPECT_NE(face, CgalMesh::null_face()) << "CGAL rejected triangle " << f;
  }
  return result;
}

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

Curve fromCgal(Polyline polyline, const Vector3d& normal) {
  Curve curve;
  curve.closed = polyline.size() > 1 && polyline.front() == polyline.back();
  if (curve.closed) polyline.pop_back();
  curve.points = polyline.size();
  Vector3d u, v;
  referenceBasis(normal, u, v);
  std::vector<Kernel::Point_2> flat;
  for (std::size_t i = 0; i < polyline.size(); ++i) {
    const Vector3d p = toEigen(polyline[i]);
    curve.centroid += p;
    flat.emplace_back(p.dot(u), p.dot(v));
    const std::size_t j = i + 1 < polyline.size() ? i + 1 : 0;
    if (j != 0 || curve.closed)
      curve.length += std::sqrt(CGAL::to_double(CGAL::squared_distance(polyline[i], polyline[j])));
  }
  curve.centroid /= static_cast<double>(polyline.size());
  std::vector<Kernel::Point_2> hull;
  CGAL::convex_hull_2(flat.begin(), flat.end(), std::back_inserter(hull));
  for (std::size_t i = 0; hull.size() >= 2 && i < hull.size(); ++i)
    curve.hull += std::sqrt(CGAL::squared_distance(hull[i], hull[(i + 1) % hull.size()]));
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

void compareOnBody(const Mesh& body, const std::string& what) {
  const Result<HalfedgeMesh> topology = HalfedgeMesh::build(body);
  ASSERT_TRUE(topology.isOk()) << topology.status().toString();
  const CgalMesh cgalMesh = toCgal(body);
  ASSERT_TRUE(CGAL::is_closed(cgalMesh));
  CGAL::Polygon_mesh_slicer<CgalMesh, Kernel> slicer(cgalMesh);

  for (const NamedPlane& named : planesFor(body)) {
    SCOPED_TRACE(what + ", " + named.name);
    const geometry::Plane& plane = named.plane;
    std::vector<Curve> ours;
    for (const geometry::CutLoop& loop : geometry::cutLoops(topology.value(), body, plane))
      ours.push_back(fromOurs(loop, plane.normal));
    std::vector<Polyline> polylines;
    slicer(Kernel::Plane_3(Kernel::Point_3(plane.origin.x(), plane.origin.y(), plane.origin.z()),
                           Kernel::Vector_3(plane.normal.x(), plane.normal.y(), plane.normal.z())),
           std::back_inserter(polylines));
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

// Body 0 is the default body; 1 … 50 have random sliders with that seed. Three tests of 17 bodies
// each: under ctest every test is a process that loads the 40 MB basis, so one per body would
// spend a minute loading it.
constexpr unsigned kBodies = 51, kBodiesPerTest = 17;

class CgalGirth : public ::testing::TestWithParam<unsigned> {};

TEST_P(CgalGirth, LoopsAndHullPerimetersMatchCgal) {
  const BodyBasis& basis = testing::bodyBasis();
  for (unsigned seed = GetParam() * kBodiesPerTest;
       seed < std::min(kBodies, (GetParam() + 1) * kBodiesPerTest); ++seed) {
    const SliderValues sliders = seed == 0 ? SliderValues{} : testing::randomSliders(basis, seed);
    const Result<Mesh> body = basis.build(sliders);
    ASSERT_TRUE(body.isOk()) << body.status().toString();
    compareOnBody(body.value(), "body " + std::to_string(seed));
  }
}

INSTANTIATE_TEST_SUITE_P(Bodies, CgalGirth,
                         ::testing::Range(0u, (kBodies + kBodiesPerTest - 1) / kBodiesPerTest));

}  // namespace
}  // namespace bodyfit
