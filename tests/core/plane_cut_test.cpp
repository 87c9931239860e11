// Plane cuts against closed forms (polygon and ellipse perimeters, sphere bounds), the degenerate
// placements a tape plane can take (through vertices, along edges and faces, tangent, missing),
// structural invariants over every test mesh, and the per-cut time on the default body.
#include "geometry/plane_cut.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/basis_fixture.h"
#include "core/test_meshes.h"

namespace bodyfit {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using geometry::CutLoop;
using geometry::CutPoint;
using geometry::Plane;

constexpr double kPi = 3.14159265358979323846;
// Test meshes store float positions: a coordinate of size r is off by up to r·2^-24.
constexpr double kFloat = 0x1p-24;

HalfedgeMesh topologyOf(const Mesh& mesh) {
  Result<HalfedgeMesh> built = HalfedgeMesh::build(mesh);
  EXPECT_TRUE(built.isOk()) << built.status().toString();
  if (!built.isOk()) return HalfedgeMesh::build(testing::unitTetrahedron()).value();
  return std::move(built).value();
}

Plane plane(const Vector3d& origin, const Vector3d& normal) {
  Plane p;
  p.origin = origin;
  p.normal = normal.normalized();
  return p;
}

Plane horizontal(double y) { return plane({0, y, 0}, Vector3d::UnitY()); }

std::vector<Vector3d> positions(const std::vector<CutPoint>& points) {
  std::vector<Vector3d> result;
  for (const CutPoint& p : points) result.push_back(p.position);
  return result;
}

double loopLength(const CutLoop& loop) {
  return geometry::closedPolylineLength(positions(loop.points));
}

double openLength(const CutLoop& loop) {
  double length = 0;
  for (std::size_t i = 1; i < loop.points.size(); ++i)
    length += (loop.points[i].position - loop.points[i - 1].position).norm();
  return length;
}

std::vector<Vector2d> inPlane(const std::vector<CutPoint>& points, const Vector3d& normal) {
  Vector3d u, v;
  geometry::planeBasis(normal, u, v);
  std::vector<Vector2d> flat;
  for (const CutPoint& p : points) flat.emplace_back(p.position.dot(u), p.position.dot(v));
  return flat;
}

// The tape-measure girth: perimeter of the loop's convex hull in plane coordinates.
double hullPerimeter(const CutLoop& loop, const Vector3d& normal) {
  const std::vector<Vector2d> flat = inPlane(loop.points, normal);
  const std::vector<uint32_t> hull = geometry::convexHull(flat);
  double length = 0;
  for (std::size_t i = 0; hull.size() >= 2 && i < hull.size(); ++i)
    length += (flat[hull[(i + 1) % hull.size()]] - flat[hull[i]]).norm();
  return length;
}

// Twice the signed area in plane coordinates: positive for a counter-clockwise loop seen from the
// side the normal points to.
double signedArea2(const CutLoop& loop, const Vector3d& normal) {
  const std::vector<Vector2d> flat = inPlane(loop.points, normal);
  double area = 0;
  for (std::size_t i = 0; i < flat.size(); ++i) {
    const Vector2d& p = flat[i];
    const Vector2d& q = flat[(i + 1) % flat.size()];
    area += p.x() * q.y() - p.y() * q.x();
  }
  return area;
}

Vector3d centroid(const CutLoop& loop) {
  Vector3d sum = Vector3d::Zero();
  for (const CutPoint& p : loop.points) sum += p.position;
  return sum / static_cast<double>(loop.points.size());
}

Mesh translated(Mesh mesh, const Vector3d& offset) {
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) mesh.setVertex(v, mesh.vertex(v) + offset);
  return mesh;
}

Mesh joined(const Mesh& first, const Mesh& second) {
  Mesh mesh = first;
  const auto offset = static_cast<uint32_t>(first.vertexCount());
  mesh.positions.insert(mesh.positions.end(), second.positions.begin(), second.positions.end());
  for (uint32_t i : second.indices) mesh.indices.push_back(i + offset);
  return mesh;
}

// Every structural promise of cutLoops on one mesh and plane; returns the loops.
std::vector<CutLoop> checkedCut(const Mesh& mesh, const Plane& plane, const std::string& what) {
  SCOPED_TRACE(what);
  const HalfedgeMesh topology = topologyOf(mesh);
  const std::vector<CutLoop> loops = geometry::cutLoops(topology, mesh, plane);

  // Faces around each undirected edge and each vertex, to check that consecutive points lie on
  // one face.
  std::map<std::pair<uint32_t, uint32_t>, std::vector<uint32_t>> edgeFaces;
  std::vector<std::vector<uint32_t>> vertexFaces(mesh.vertexCount());
  for (uint32_t h = 0; h < topology.halfedgeCount(); ++h) {
    const uint32_t a = topology.tail(h), b = topology.tip(h);
    edgeFaces[{std::min(a, b), std::max(a, b)}].push_back(topology.face(h));
    vertexFaces[a].push_back(topology.face(h));
  }
  auto key = [](const CutPoint& p) {
    return std::make_pair(std::min(p.a, p.b), std::max(p.a, p.b));
  };
  // The walk drops a point equal to the one before it (around a vertex on the plane, along a
  // zero-area triangle, or where rounding lands two crossings on one point), so the points either
  // side of dropped ones share a face only through them: collect, for every crossing position
  // (by the header's formula), the faces of all edges and vertices there.
  using Key3 = std::tuple<double, double, double>;
  auto key3 = [](const Vector3d& x) { return Key3(x.x(), x.y(), x.z()); };
  std::map<Key3, std::set<uint32_t>> facesAt;
  for (const auto& [edge, faces] : edgeFaces) {
    uint32_t a = edge.first, b = edge.second;
    double dA = plane.signedDistance(mesh.vertex(a)), dB = plane.signedDistance(mesh.vertex(b));
    if ((dA >= 0) == (dB >= 0)) continue;
    if (dA < 0) std::swap(a, b), std::swap(dA, dB);
    const double t = std::clamp(dA / (dA - dB), 0.0, 1.0);
    const Vector3d x = (1 - t) * mesh.vertex(a) + t * mesh.vertex(b);
    facesAt[key3(x)].insert(faces.begin(), faces.end());
    for (uint32_t v : {a, b}) {
      if (x == mesh.vertex(v))
        facesAt[key3(x)].insert(vertexFaces[v].begin(), vertexFaces[v].end());
    }
  }
  auto facesOf = [&](const CutPoint& p) {
    std::set<uint32_t> faces(edgeFaces[key(p)].begin(), edgeFaces[key(p)].end());
    const auto found = facesAt.find(key3(p.position));
    if (found != facesAt.end()) faces.insert(found->second.begin(), found->second.end());
    return faces;
  };
  double scale = 1;
  for (float x : mesh.positions) scale = std::max(scale, std::fabs(static_cast<double>(x)));

  std::map<std::pair<uint32_t, uint32_t>, int> uses;
  for (const CutLoop& loop : loops) {
    EXPECT_FALSE(loop.points.empty());
    for (std::size_t i = 0; i < loop.points.size(); ++i) {
      const CutPoint& p = loop.points[i];
      if (edgeFaces.count(key(p)) == 0) {
        ADD_FAILURE() << "not a mesh edge: " << p.a << "-" << p.b;
        continue;
      }
      EXPECT_GE(plane.signedDistance(mesh.vertex(p.a)), 0);
      EXPECT_LT(plane.signedDistance(mesh.vertex(p.b)), 0);
      EXPECT_GE(p.t, 0);
      EXPECT_LE(p.t, 1);
      EXPECT_LE((p.position - ((1 - p.t) * mesh.vertex(p.a) + p.t * mesh.vertex(p.b))).norm(),
                1e-12 * scale);
      EXPECT_LE(std::fabs(plane.signedDistance(p.position)), 1e-12 * scale);
      ++uses[key(p)];
      const bool last = i + 1 == loop.points.size();
      if (last && (!loop.closed || loop.points.size() < 2)) continue;
      const CutPoint& q = loop.points[last ? 0 : i + 1];
      EXPECT_NE(p.position, q.position) << "repeated point";
      const std::set<uint32_t> fp = facesOf(p), fq = facesOf(q);
      EXPECT_TRUE(std::any_of(fp.begin(), fp.end(), [&](uint32_t f) { return fq.count(f) > 0; }))
          << "jump between point " << i << " and the next";
    }
  }
  // Every crossing is on some loop (as its own point or a repeat of one), and on a manifold
  // every crossing edge is walked at most once.
  std::set<Key3> onLoops;
  for (const CutLoop& loop : loops) {
    for (const CutPoint& p : loop.points) onLoops.insert(key3(p.position));
  }
  for (const auto& [position, faces] : facesAt) {
    EXPECT_EQ(onLoops.count(position), 1u)
        << "crossing at " << std::get<0>(position) << ", " << std::get<1>(position) << ", "
        << std::get<2>(position) << " is on no loop";
  }
  if (topology.nonManifoldEdgeCount() == 0) {
    for (const auto& [edge, count] : uses) EXPECT_EQ(count, 1) << edge.first << "-" << edge.second;
    if (topology.boundaryHalfedgeCount() == 0) {
      for (const CutLoop& loop : loops) EXPECT_TRUE(loop.closed);
    }
  }
  return loops;
}

// --- Closed forms -----------------------------------------------------------------------------

TEST(PlaneCut, CylinderAtMidHeightIsTheExactPolygon) {
  const double r = 100;
  for (int n : {3, 4, 7, 64, 256}) {
    SCOPED_TRACE(n);
    const Mesh mesh = testing::cylinder(r, 200, n);
    const auto loops = checkedCut(mesh, horizontal(100), "cylinder");
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_TRUE(loops[0].closed);
    // n side edges plus n quad diagonals, the latter on the chords.
    EXPECT_EQ(loops[0].points.size(), 2u * n);
    const double polygon = 2 * n * r * std::sin(kPi / n);
    const double tolerance = 4 * kFloat * polygon;  // float vertices, relative 2^-24 each
    EXPECT_NEAR(loopLength(loops[0]), polygon, tolerance);
    EXPECT_NEAR(hullPerimeter(loops[0], Vector3d::UnitY()), polygon, tolerance);
    EXPECT_NEAR(centroid(loops[0]).y(), 100, 1e-9);
  }
}

TEST(PlaneCut, ObliqueCylinderCutIsAnInscribedEllipsePolygon) {
  // A plane tilted by θ from horizontal cuts the cylinder x² + z² = r² in the ellipse with
  // semi-axes a = r / cos θ (along the tilt) and b = r. The prism's side edges at azimuths
  // φ_k = 2πk/n meet it at ellipse parameter φ_k, so the cut is that inscribed n-gon.
  const double r = 50, h = 400;
  const int n = 512;
  const Mesh mesh = testing::cylinder(r, h, n);
  for (double theta : {0.3, 0.6, 0.9}) {
    SCOPED_TRACE(theta);
    const Vector3d normal(std::sin(theta), std::cos(theta), 0);
    const auto loops = checkedCut(mesh, plane({0, h / 2, 0}, normal), "oblique");
    ASSERT_EQ(loops.size(), 1u);
    const double a = r / std::cos(theta), b = r;
    auto ellipse = [&](double phi) { return Vector2d(a * std::cos(phi), b * std::sin(phi)); };
    auto polygonPerimeter = [&](int samples) {
      double length = 0;
      for (int k = 0; k < samples; ++k)
        length += (ellipse(2 * kPi * (k + 1) / samples) - ellipse(2 * kPi * k / samples)).norm();
      return length;
    };
    const double inscribed = polygonPerimeter(n);
    const double hull = hullPerimeter(loops[0], normal);
    EXPECT_NEAR(hull, inscribed, 4 * kFloat * a / b * inscribed);
    EXPECT_NEAR(loopLength(loops[0]), inscribed, 4 * kFloat * a / b * inscribed);

    // Against the ellipse itself: a chord spanning Δφ = 2π/n falls short of its arc by at most
    // (κ·ℓ)²/24 of its length, and κ·ℓ <= (a/b)·Δφ on this ellipse, so the inscribed polygon is
    // shorter than the ellipse by less than (a/b)²·Δφ²/24 of the perimeter (≈ 1e-5 here).
    const double fine = polygonPerimeter(1 << 20);
    const double deficit = std::pow(a / b * 2 * kPi / n, 2) / 24;
    EXPECT_LT(hull, fine);
    EXPECT_GT(hull, fine * (1 - deficit));
    // Ramanujan's first approximation matches the perimeter's series in h = ((a − b)/(a + b))²
    // through h², leaving about h³/512 relative (3e-7 at θ = 0.9): allow twice that.
    const double ramanujan = kPi * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
    const double hh = std::pow((a - b) / (a + b), 2);
    // (The 2^20-gon's own rounding, ~1e-12 relative, sets a floor.)
    const double ramanujanError = std::max(std::pow(hh, 3) / 256, 1e-10) * ramanujan;
    EXPECT_NEAR(fine, ramanujan, ramanujanError);
    EXPECT_GT(hull, ramanujan * (1 - deficit) - ramanujanError);
  }
}

TEST(PlaneCut, SphereCutsLieBetweenTheInscribedAndCircumscribedCircles) {
  // The polyhedron lies inside the sphere of radius r and contains the ball of radius d (its
  // smallest face-plane distance), so each convex cut at height y lies between the circles of
  // radius √(d² − y²) and √(r² − y²), and so does its perimeter.
  const double r = 100;
  const std::vector<std::pair<std::string, Mesh>> spheres = {
      {"icosphere", testing::icosphere(r, 4)}, {"uvSphere", testing::uvSphere(r, 64, 128)}};
  for (const auto& [name, mesh] : spheres) {
    double d = r;
    for (std::size_t f = 0; f < mesh.triangleCount(); ++f) {
      const Vector3d p = mesh.vertex(mesh.indices[3 * f]), q = mesh.vertex(mesh.indices[3 * f + 1]),
                     s = mesh.vertex(mesh.indices[3 * f + 2]);
      d = std::min(d, std::fabs((q - p).cross(s - p).normalized().dot(p)));
    }
    for (double y : {-83.0, -50.5, 0.25, 31.0, 75.0, 90.0}) {
      SCOPED_TRACE(name + " at " + std::to_string(y));
      const auto loops = checkedCut(mesh, horizontal(y), name);
      ASSERT_EQ(loops.size(), 1u);
      const double perimeter = hullPerimeter(loops[0], Vector3d::UnitY());
      EXPECT_LE(perimeter, 2 * kPi * std::sqrt(r * r - y * y) * (1 + kFloat));
      EXPECT_GE(perimeter, 2 * kPi * std::sqrt(d * d - y * y) * (1 - kFloat));
      // Convex: the loop is its own hull.
      EXPECT_NEAR(loopLength(loops[0]), perimeter, 1e-9 * perimeter);
    }
  }
}

TEST(PlaneCut, TorusThroughItsAxisGivesTwoTubeLoops) {
  const double R = 30, r = 10;
  const int minor = 24;
  const Mesh mesh = testing::torus(R, r, 48, minor);
  const Vector3d normal = Vector3d::UnitX();
  // x = 0 meets the tube where the major ring sits at u = ±90°, through its vertices (in float,
  // x = ρ·cos(π/2) is ~1e-15, not 0), so each loop is the minor 24-gon.
  const auto loops = checkedCut(mesh, plane({0, 0, 0}, normal), "torus x = 0");
  ASSERT_EQ(loops.size(), 2u);
  const double polygon = 2 * minor * r * std::sin(kPi / minor);
  std::vector<double> z;
  for (const CutLoop& loop : loops) {
    EXPECT_TRUE(loop.closed);
    EXPECT_NEAR(hullPerimeter(loop, normal), polygon, 1e-4);
    EXPECT_GT(signedArea2(loop, normal), 0);
    z.push_back(centroid(loop).z());
  }
  std::sort(z.begin(), z.end());
  EXPECT_NEAR(z[0], -R, 0.5);
  EXPECT_NEAR(z[1], R, 0.5);
}

TEST(PlaneCut, TorusAtItsEquatorGivesOuterAndInnerRings) {
  // The section is an annulus: its outer boundary runs counter-clockwise and its hole clockwise.
  const Mesh mesh = testing::torus(30, 10, 48, 24);
  const auto loops = checkedCut(mesh, horizontal(0.5), "torus y = 0.5");
  ASSERT_EQ(loops.size(), 2u);
  const double a0 = signedArea2(loops[0], Vector3d::UnitY());
  const double a1 = signedArea2(loops[1], Vector3d::UnitY());
  EXPECT_LT(a0 * a1, 0);
  const CutLoop& outer = a0 > 0 ? loops[0] : loops[1];
  const CutLoop& inner = a0 > 0 ? loops[1] : loops[0];
  EXPECT_GT(loopLength(outer), loopLength(inner));
  EXPECT_NEAR(centroid(outer).norm(), 0.5, 1e-4);  // on the axis, up to float rounding
  EXPECT_NEAR(centroid(inner).norm(), 0.5, 1e-4);
}

TEST(PlaneCut, TwoBoxesGiveTwoLoops) {
  const Mesh mesh = joined(testing::box(2, 3, 4), translated(testing::box(1, 3, 6), {10, 0, 0}));
  const auto loops = checkedCut(mesh, horizontal(1.5), "two boxes");
  ASSERT_EQ(loops.size(), 2u);
  std::vector<double> perimeters = {hullPerimeter(loops[0], Vector3d::UnitY()),
                                    hullPerimeter(loops[1], Vector3d::UnitY())};
  std::sort(perimeters.begin(), perimeters.end());
  EXPECT_NEAR(perimeters[0], 2 * (2 + 4), 1e-12);  // the box is made of float-exact numbers
  EXPECT_NEAR(perimeters[1], 2 * (1 + 6), 1e-12);
  for (const CutLoop& loop : loops) EXPECT_GT(signedArea2(loop, Vector3d::UnitY()), 0);
}

TEST(PlaneCut, LoopsRunCounterClockwiseAroundTheNormalOnOutwardMeshes) {
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> offset(-0.8, 0.8);
  const Mesh sphere = testing::icosphere(1, 3);
  for (int trial = 0; trial < 20; ++trial) {
    const Vector3d normal = Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    const Plane p = plane(offset(rng) * normal, normal);
    const auto loops = checkedCut(sphere, p, "sphere");
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_GT(signedArea2(loops[0], normal), 0);
    // An inward-facing mesh gives the same points the other way round.
    const auto back = checkedCut(testing::reversed(sphere), p, "reversed sphere");
    ASSERT_EQ(back.size(), 1u);
    EXPECT_LT(signedArea2(back[0], normal), 0);
    EXPECT_NEAR(loopLength(back[0]), loopLength(loops[0]), 1e-12);
  }
}

// --- Open meshes ------------------------------------------------------------------------------

TEST(PlaneCut, OpenGridGivesOneWholeOpenCurve) {
  const int nx = 6, ny = 4;
  const Mesh grid = testing::openGrid(nx, ny, 1);
  auto onBoundary = [&](const Vector3d& p) {
    return std::fabs(p.x()) < 1e-12 || std::fabs(p.x() - nx) < 1e-12 || std::fabs(p.y()) < 1e-12 ||
           std::fabs(p.y() - ny) < 1e-12;
  };
  struct Line {
    Vector3d origin, normal;
    double length;  // of the line inside [0, nx] × [0, ny]
  };
  // The last runs from (0, 2.5) down to (6, 0.1): its lowest-numbered face is mid-curve, at the
  // bottom row's left end, so the curve is only whole if the walk goes both ways from there.
  const Vector3d falling = Vector3d(6, -2.4, 0).normalized();
  const std::vector<Line> lines = {
      {{2.5, 0, 0}, Vector3d::UnitX(), ny},
      {{2.5, 0, 0}, -Vector3d::UnitX(), ny},
      {{0, 1.5, 0}, Vector3d::UnitY(), nx},
      {{0, 2.5, 0}, Vector3d(falling.y(), -falling.x(), 0), std::hypot(6.0, 2.4)},
      {{0, 2.5, 0}, Vector3d(-falling.y(), falling.x(), 0), std::hypot(6.0, 2.4)},
  };
  for (const Line& line : lines) {
    SCOPED_TRACE(::testing::Message() << "normal " << line.normal.transpose());
    const auto loops = checkedCut(grid, plane(line.origin, line.normal), "grid");
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_FALSE(loops[0].closed);
    EXPECT_TRUE(onBoundary(loops[0].points.front().position));
    EXPECT_TRUE(onBoundary(loops[0].points.back().position));
    EXPECT_NEAR(openLength(loops[0]), line.length, 1e-9);
  }
}

TEST(PlaneCut, OpenGridAlongAGridLineGivesItsVertices) {
  const Mesh grid = testing::openGrid(6, 4, 1);
  // x = 2 holds a column of vertices: each is "above", and the crossings at t = 0 collapse onto
  // them, one point each.
  const auto loops = checkedCut(grid, plane({2, 0, 0}, -Vector3d::UnitX()), "grid x = 2");
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_FALSE(loops[0].closed);
  ASSERT_EQ(loops[0].points.size(), 5u);
  for (const CutPoint& p : loops[0].points) {
    EXPECT_EQ(p.t, 0);
    EXPECT_EQ(p.position.x(), 2);
  }
  EXPECT_NEAR(openLength(loops[0]), 4, 1e-12);
  // With the normal the other way the column is still "above" and nothing crosses between it and
  // the x < 2 side; the walk finds the x > 2 side's edges instead, again at the column.
  const auto other = checkedCut(grid, plane({2, 0, 0}, Vector3d::UnitX()), "grid x = 2, +x");
  ASSERT_EQ(other.size(), 1u);
  EXPECT_NEAR(openLength(other[0]), 4, 1e-12);
}

TEST(PlaneCut, CutsEveryTestMeshWithoutBreakingItsInvariants) {
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss;
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    const BoundingBox box = boundingBox(mesh);
    for (const Mesh& m : {mesh, testing::reversed(mesh)}) {
      for (int trial = 0; trial < 25; ++trial) {
        const Vector3d normal = Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
        const Vector3d origin =
            box.center() + 0.4 * box.size().cwiseProduct(Vector3d(gauss(rng), gauss(rng), 0));
        checkedCut(m, plane(origin, normal), name);
      }
      // Axis planes through the centre and through every vertex: on-plane vertices everywhere.
      for (int axis = 0; axis < 3; ++axis) {
        for (double sign : {1.0, -1.0}) {
          const Vector3d normal = sign * Vector3d::Unit(axis);
          checkedCut(m, plane(box.center(), normal), name + " centre");
          for (std::size_t v = 0; v < m.vertexCount(); ++v)
            checkedCut(m, plane(m.vertex(v), normal), name + " vertex " + std::to_string(v));
        }
      }
    }
  }
}

// --- Degenerate placements --------------------------------------------------------------------

TEST(PlaneCut, PlaneThroughVerticesKeepsTheLoopWhole) {
  // y = 0 holds the octahedron's four equatorial vertices: the cut is the square through them.
  const Mesh octahedron = testing::octahedron(1);
  for (double sign : {1.0, -1.0}) {
    const auto loops = checkedCut(octahedron, plane({0, 0, 0}, sign * Vector3d::UnitY()), "octa");
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_TRUE(loops[0].closed);
    EXPECT_EQ(loops[0].points.size(), 4u);
    EXPECT_NEAR(loopLength(loops[0]), 4 * std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(hullPerimeter(loops[0], Vector3d::UnitY()), 4 * std::sqrt(2.0), 1e-12);
  }
  // A tilted plane through exactly one vertex of a sphere: the girth is continuous there.
  const Mesh sphere = testing::icosphere(100, 3);
  const Vector3d normal = Vector3d(0.3, 1, -0.2).normalized();
  for (std::size_t v : {0u, 17u, 200u}) {
    const Vector3d p = sphere.vertex(v);
    const auto loops = checkedCut(sphere, plane(p, normal), "sphere vertex");
    ASSERT_EQ(loops.size(), 1u);
    const auto& points = loops[0].points;
    EXPECT_EQ(std::count_if(points.begin(), points.end(),
                            [&](const CutPoint& q) { return q.position == p; }),
              1);
    const double at = hullPerimeter(loops[0], normal);
    for (double offset : {-1e-7, 1e-7}) {
      const auto near = checkedCut(sphere, plane(p + offset * normal, normal), "near vertex");
      ASSERT_EQ(near.size(), 1u);
      EXPECT_NEAR(hullPerimeter(near[0], normal), at, 1e-5);
    }
  }
}

TEST(PlaneCut, PlaneAlongEdgesGivesTheSectionThroughThem) {
  // x = z contains the box edges x = z = 0 and x = z = 1; the section is the 1 × √2 rectangle.
  const Mesh box = testing::box(1, 1, 1);
  for (double sign : {1.0, -1.0}) {
    const Vector3d normal = sign * Vector3d(1, 0, -1).normalized();
    const auto loops = checkedCut(box, plane({0, 0, 0}, normal), "box x = z");
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_TRUE(loops[0].closed);
    EXPECT_NEAR(hullPerimeter(loops[0], normal), 2 + 2 * std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(loopLength(loops[0]), 2 + 2 * std::sqrt(2.0), 1e-12);
  }
}

TEST(PlaneCut, PlaneThroughAFaceBelongsToTheAboveSide) {
  // z = 0 holds the box's bottom face. Facing +z every vertex is above: nothing crosses. Facing
  // −z the face is above and the rest below: the loop is the face's rim.
  const Mesh box = testing::box(2, 3, 4);
  EXPECT_TRUE(checkedCut(box, plane({0, 0, 0}, Vector3d::UnitZ()), "+z").empty());
  const auto loops = checkedCut(box, plane({0, 0, 0}, -Vector3d::UnitZ()), "-z");
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_TRUE(loops[0].closed);
  EXPECT_EQ(loops[0].points.size(), 4u);
  EXPECT_NEAR(loopLength(loops[0]), 10, 1e-12);
  EXPECT_NEAR(hullPerimeter(loops[0], -Vector3d::UnitZ()), 10, 1e-12);
  // The top face z = 4 likewise, from the other side.
  EXPECT_TRUE(checkedCut(box, plane({0, 0, 4}, -Vector3d::UnitZ()), "top -z").empty());
  const auto top = checkedCut(box, plane({0, 0, 4}, Vector3d::UnitZ()), "top +z");
  ASSERT_EQ(top.size(), 1u);
  EXPECT_NEAR(loopLength(top[0]), 10, 1e-12);
}

TEST(PlaneCut, TangentPlaneAtAPoleGivesAPointOrNothing) {
  const double r = 1;
  const Mesh sphere = testing::uvSphere(r, 8, 12);  // the north pole is exactly (0, 1, 0)
  // Facing up, the pole is the only vertex above: a loop of one point and girth 0.
  const auto touching = checkedCut(sphere, horizontal(r), "tangent +y");
  ASSERT_EQ(touching.size(), 1u);
  EXPECT_EQ(touching[0].points.size(), 1u);
  EXPECT_EQ(touching[0].points[0].position, Vector3d(0, r, 0));
  EXPECT_EQ(hullPerimeter(touching[0], Vector3d::UnitY()), 0);
  EXPECT_EQ(loopLength(touching[0]), 0);
  // Facing down, every vertex is above.
  EXPECT_TRUE(checkedCut(sphere, plane({0, r, 0}, -Vector3d::UnitY()), "tangent -y").empty());
  // Just above the pole nothing; just below, a tiny loop.
  EXPECT_TRUE(checkedCut(sphere, horizontal(r + 1e-12), "above").empty());
  const auto below = checkedCut(sphere, horizontal(r - 1e-9), "below");
  ASSERT_EQ(below.size(), 1u);
  EXPECT_EQ(below[0].points.size(), 12u);
  EXPECT_LT(hullPerimeter(below[0], Vector3d::UnitY()), 1e-3);
}

TEST(PlaneCut, PlaneMissingTheMeshGivesNoLoops) {
  const Mesh box = testing::box(1, 2, 3);
  for (double y : {-1.0, -1e-9, 2 + 1e-9, 50.0}) {
    EXPECT_TRUE(checkedCut(box, horizontal(y), "miss").empty()) << y;
  }
  EXPECT_TRUE(checkedCut(box, plane({0, 0, 10}, Vector3d(1, 1, 1).normalized()), "far").empty());
}

// The unit-ish box with a zero-area triangle: vertical edge 0–4 is split at its midpoint M on one
// side only, and the triangle (0, 4, M) with three collinear corners closes the T-junction.
Mesh boxWithSliver() {
  Mesh mesh = testing::box(2, 2, 2);
  const auto m = static_cast<uint32_t>(mesh.vertexCount());
  mesh.positions.insert(mesh.positions.end(), {0.0f, 0.0f, 1.0f});
  // box(): quad(0, 4, 6, 2) → triangles (0, 4, 6), (0, 6, 2); split (0, 4, 6) at M on 0–4.
  bool split = false;
  for (std::size_t f = 0; f < mesh.triangleCount(); ++f) {
    uint32_t* t = &mesh.indices[3 * f];
    if (t[0] == 0 && t[1] == 4 && t[2] == 6) {
      t[1] = m;
      mesh.indices.insert(mesh.indices.end(), {m, 4, 6, 0, 4, m});
      split = true;
      break;
    }
  }
  EXPECT_TRUE(split);
  return mesh;
}

TEST(PlaneCut, ZeroAreaTrianglesAreWalkedThrough) {
  const Mesh mesh = boxWithSliver();
  const HalfedgeMesh topology = topologyOf(mesh);
  ASSERT_TRUE(topology.validate().isOk()) << topology.validate().toString();
  // z = 1 runs exactly through M, the sliver's middle corner.
  for (double z : {0.5, 1.0, 1.5, 1e-9, 2 - 1e-9}) {
    for (double sign : {1.0, -1.0}) {
      SCOPED_TRACE(z * sign);
      const Vector3d normal = sign * Vector3d::UnitZ();
      const auto loops = checkedCut(mesh, plane({0, 0, z}, normal), "sliver");
      ASSERT_EQ(loops.size(), 1u);
      EXPECT_TRUE(loops[0].closed);
      EXPECT_NEAR(hullPerimeter(loops[0], normal), 8, 1e-9);
      EXPECT_NEAR(loopLength(loops[0]), 8, 1e-9);
    }
  }
  // A plane through the whole sliver (x = 0, the face it lies in) and one across it.
  checkedCut(mesh, plane({0, 0, 0}, -Vector3d::UnitX()), "sliver face");
  checkedCut(mesh, plane({0, 0, 1}, Vector3d(1, 0, 1).normalized()), "sliver oblique");
}

TEST(PlaneCut, LoopsTouchingAtAVertexStaySeparate) {
  // Two tetrahedra share only the origin; a plane through it cuts a triangle out of each, the
  // two meeting at the origin. The walk goes face to face, so they stay two loops.
  const Mesh mesh = testing::tetrahedraSharingVertex();
  const Vector3d normal = Vector3d(1, -2, 0.3).normalized();
  const auto loops = checkedCut(mesh, plane({0, 0, 0}, normal), "shared vertex");
  ASSERT_EQ(loops.size(), 2u);
  // First tetrahedron: corners (1,0,0) and (0,0,1) above, (0,1,0) below; the section is the
  // triangle (0, p, q) with p on (1,0,0)–(0,1,0) and q on (0,0,1)–(0,1,0). The mirror image
  // through the origin is the other loop.
  const Vector3d p(2.0 / 3, 1.0 / 3, 0), q(0, 0.3 / 2.3, 2.0 / 2.3);
  const double perimeter = p.norm() + q.norm() + (p - q).norm();
  for (const CutLoop& loop : loops) {
    EXPECT_TRUE(loop.closed);
    ASSERT_EQ(loop.points.size(), 3u);
    EXPECT_EQ(std::count_if(loop.points.begin(), loop.points.end(),
                            [](const CutPoint& c) { return c.position.isZero(); }),
              1);
    EXPECT_NEAR(loopLength(loop), perimeter, 1e-7);
    EXPECT_NEAR(hullPerimeter(loop, normal), perimeter, 1e-7);
  }
  EXPECT_NEAR((centroid(loops[0]) + centroid(loops[1])).norm(), 0, 1e-7);
}

// --- Basis and lengths ------------------------------------------------------------------------

TEST(PlaneCut, PlaneBasisIsRightHandedAndOrthonormal) {
  // The axes, both signs of zero in z (the formula branches on its sign), and almost −z.
  std::vector<Vector3d> normals = {Vector3d::UnitX(),        Vector3d::UnitY(),
                                   Vector3d::UnitZ(),        -Vector3d::UnitX(),
                                   -Vector3d::UnitY(),       -Vector3d::UnitZ(),
                                   Vector3d(1, 0, -0.0),     Vector3d(0, 1, -0.0),
                                   Vector3d(0.6, 0.8, -0.0), Vector3d(1e-300, 0, -1).normalized()};
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss;
  for (int i = 0; i < 1000; ++i)
    normals.push_back(Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized());
  for (const Vector3d& n : normals) {
    Vector3d u, v;
    geometry::planeBasis(n, u, v);
    EXPECT_NEAR(u.norm(), 1, 4e-16 * 4);
    EXPECT_NEAR(v.norm(), 1, 4e-16 * 4);
    EXPECT_NEAR(u.dot(v), 0, 4e-16 * 4);
    EXPECT_NEAR(u.dot(n), 0, 4e-16 * 4);
    EXPECT_NEAR(v.dot(n), 0, 4e-16 * 4);
    EXPECT_LT((u.cross(v) - n).norm(), 4e-16 * 4) << n.transpose();
  }
}

TEST(PlaneCut, ClosedPolylineLengthClosesTheLoop) {
  EXPECT_EQ(geometry::closedPolylineLength({}), 0);
  EXPECT_EQ(geometry::closedPolylineLength({Vector3d(1, 2, 3)}), 0);
  EXPECT_EQ(geometry::closedPolylineLength({Vector3d(0, 0, 0), Vector3d(3, 4, 0)}), 10);
  EXPECT_EQ(geometry::closedPolylineLength(
                {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(1, 1, 0), Vector3d(0, 1, 0)}),
            4);
}

// --- The body ---------------------------------------------------------------------------------

TEST(PlaneCut, BodyCutsFindTheLimbsAndRunInMicroseconds) {
  const Mesh body = testing::bodyBasis().build({}).value();
  const HalfedgeMesh topology = topologyOf(body);
  const double height = boundingBox(body).size().y();
  // Thighs: two loops; mid-calf: two loops; chest, above the hands: torso and two arms.
  EXPECT_EQ(geometry::cutLoops(topology, body, horizontal(0.40 * height)).size(), 2u);
  EXPECT_EQ(geometry::cutLoops(topology, body, horizontal(0.15 * height)).size(), 2u);
  EXPECT_EQ(geometry::cutLoops(topology, body, horizontal(0.70 * height)).size(), 3u);
  checkedCut(body, horizontal(0.55 * height), "body hips");

  // 15 planes through the body, as a measurement pass uses.
  std::vector<Plane> planes;
  for (int k = 0; k < 12; ++k) planes.push_back(horizontal((0.05 + 0.07 * k) * height));
  for (const Vector3d& n : {Vector3d(1, 0.3, 0), Vector3d(0.2, 1, 0.1), Vector3d(0, 1, 0.5)})
    planes.push_back(plane({0, 0.5 * height, 0}, n));
  std::size_t points = 0;
  const int repeats = 100;
  const auto start = std::chrono::steady_clock::now();
  for (int rep = 0; rep < repeats; ++rep) {
    for (const Plane& p : planes) {
      for (const CutLoop& loop : geometry::cutLoops(topology, body, p))
        points += loop.points.size();
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double perCutUs = 1e6 * seconds / (repeats * planes.size());
  std::printf(
      "[ timing   ] cutLoops on the default body (%zu vertices): %.1f us per cut, %.0f "
      "points per cut\n",
      body.vertexCount(), perCutUs, static_cast<double>(points) / (repeats * planes.size()));
  ::testing::Test::RecordProperty("cut_us", std::to_string(perCutUs));
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__)
  // Generous against a loaded 2-core machine; the target is ≲ 50 µs.
  EXPECT_LT(perCutUs, 1000);
#endif
}

}  // namespace
}  // namespace bodyfit
