#include "bodyfit/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/test_meshes.h"

namespace bodyfit {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Positions are floats: a coordinate of size r is off by up to r·2^-24 from the value asked for.
constexpr double kFloatEpsilon = 5.96e-8;

// Plain gtest (gmock is not linked): the message is printed when the check fails.
::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}

double relativeError(double actual, double expected) {
  return std::abs(actual - expected) / std::abs(expected);
}

// Smallest distance from the origin to the plane of any triangle of a convex mesh about it: the
// radius of the largest ball centred there that fits inside.
double inradius(const Mesh& mesh) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    const Eigen::Vector3d a = mesh.vertex(mesh.indices[3 * t]);
    const Eigen::Vector3d b = mesh.vertex(mesh.indices[3 * t + 1]);
    const Eigen::Vector3d c = mesh.vertex(mesh.indices[3 * t + 2]);
    d = std::min(d, std::abs((b - a).cross(c - a).normalized().dot(a)));
  }
  return d;
}

std::vector<std::string> closedGoodMeshNames() {
  return {"tetrahedron", "box",      "octahedron", "icosphere",
          "uvSphere",    "cylinder", "torus",      "twoTetrahedra"};
}

TEST(SignedVolumeTest, UnitTetrahedronIsOneSixth) {
  EXPECT_DOUBLE_EQ(signedVolume(testing::unitTetrahedron()), 1.0 / 6.0);
}

TEST(SignedVolumeTest, BoxIsExactlyTheProductOfItsSizes) {
  // Sizes exact in float, so the sum of tetrahedra is exact too.
  EXPECT_EQ(signedVolume(testing::box(2, 3, 4)), 24.0);
  EXPECT_EQ(signedVolume(testing::box(0.5, 0.25, 8)), 1.0);
  EXPECT_EQ(signedVolume(testing::box(1, 1, 1)), 1.0);
  EXPECT_EQ(signedVolume(testing::box(1024, 0.125, 3)), 384.0);
}

TEST(SignedVolumeTest, DoesNotDependOnWhereAClosedMeshIs) {
  // A box far from the origin, as a body in millimetres is: every term is huge, the sum is not.
  Mesh mesh = testing::box(2, 3, 4);
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    mesh.setVertex(v, mesh.vertex(v) + Eigen::Vector3d(1000, -2000, 500));
  }
  EXPECT_LT(relativeError(signedVolume(mesh), 24.0), 1e-12);
}

TEST(SignedVolumeTest, OctahedronIsFourThirdsRCubed) {
  EXPECT_DOUBLE_EQ(signedVolume(testing::octahedron(1.5)), 4.0 / 3.0 * 1.5 * 1.5 * 1.5);
}

TEST(SignedVolumeTest, SquarePrismIsExact) {
  // n = 4 puts the ring on the axes, so the float positions are the exact ones (up to the
  // ~1e-16 of cos(π/2)): n/2·r²·sin(2π/n)·h = 2·4·1·3.
  EXPECT_LT(relativeError(signedVolume(testing::cylinder(2, 3, 4)), 24.0), 1e-9);
}

TEST(SignedVolumeTest, CylinderIsTheExactPolygonPrism) {
  const double r = 2.0, h = 3.0;
  for (int n : {3, 5, 6, 7, 12, 64, 256}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const Mesh mesh = testing::cylinder(r, h, n);
    const double volume = signedVolume(mesh);
    // The prism over the ring actually stored (shoelace in the x-z plane; the ring runs from +x
    // towards +z): the tetrahedra from the origin must add up to it exactly.
    double twiceArea = 0;
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d p = mesh.vertex(k), q = mesh.vertex((k + 1) % n);
      twiceArea += p.x() * q.z() - q.x() * p.z();
    }
    EXPECT_LT(relativeError(volume, twiceArea / 2 * h), 1e-9);
    // The analytic prism: the only difference left is the float rounding of the ring.
    const double prism = n / 2.0 * r * r * std::sin(2 * kPi / n) * h;
    EXPECT_LT(relativeError(volume, prism), 4 * kFloatEpsilon);
    EXPECT_LT(volume, kPi * r * r * h);
  }
}

TEST(SignedVolumeTest, IcosphereIsWithinItsDiscretisationBound) {
  const double r = 2.5;
  const double ball = 4.0 / 3.0 * kPi * r * r * r;
  double previousError = ball;
  for (int level = 0; level <= 4; ++level) {
    SCOPED_TRACE("subdivisions = " + std::to_string(level));
    const Mesh mesh = testing::icosphere(r, level);
    const double volume = signedVolume(mesh);
    // Inscribed and convex: it holds the ball of its inradius and lies inside the sphere.
    const double d = inradius(mesh);
    const double slack = 1 + 8 * kFloatEpsilon;
    EXPECT_GT(volume * slack, 4.0 / 3.0 * kPi * d * d * d);
    EXPECT_LT(volume, ball * slack);
    // Each subdivision at least halves the error (it shrinks about 4× per level).
    EXPECT_LT(ball - volume, previousError / 2);
    previousError = ball - volume;
  }
  EXPECT_LT(relativeError(signedVolume(testing::icosphere(r, 4)), ball), 3e-3);  // 2.2e-3 measured
}

TEST(SignedVolumeTest, UvSphereIsWithinItsDiscretisationBound) {
  const double r = 1.0;
  const Mesh mesh = testing::uvSphere(r, 32, 64);
  const double volume = signedVolume(mesh);
  const double d = inradius(mesh);
  EXPECT_GT(volume, 4.0 / 3.0 * kPi * d * d * d);
  EXPECT_LT(volume, 4.0 / 3.0 * kPi * r * r * r);
}

TEST(SignedVolumeTest, TorusIsThePolygonSweep) {
  const double R = 3, r = 1;
  const int major = 24, minor = 12;
  const double expected =
      R * major * std::sin(2 * kPi / major) * minor / 2.0 * r * r * std::sin(2 * kPi / minor);
  EXPECT_LT(relativeError(signedVolume(testing::torus(R, r, major, minor)), expected),
            8 * kFloatEpsilon);
  // And it tends to Pappus' 2π²Rr².
  EXPECT_LT(relativeError(signedVolume(testing::torus(R, r, 256, 128)), 2 * kPi * kPi * R * r * r),
            1e-3);
}

TEST(SignedVolumeTest, ReversingOrientationNegatesTheVolume) {
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    SCOPED_TRACE(name);
    // a·(c×b) is exactly −a·(b×c) in floating point, so the sums are exact negatives.
    EXPECT_EQ(signedVolume(testing::reversed(mesh)), -signedVolume(mesh));
  }
}

TEST(SignedVolumeTest, ClosedTestMeshesAreOrientedOutwards) {
  const auto meshes = testing::allTestMeshes();
  for (const std::string& name : closedGoodMeshNames()) {
    SCOPED_TRACE(name);
    bool found = false;
    for (const auto& [meshName, mesh] : meshes) {
      if (meshName != name) continue;
      found = true;
      EXPECT_GT(signedVolume(mesh), 0.0);
    }
    EXPECT_TRUE(found);
  }
  EXPECT_DOUBLE_EQ(signedVolume(testing::twoTetrahedra()), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(signedVolume(testing::tetrahedraSharingVertex()), 2.0 / 6.0);
}

TEST(BoundingBoxTest, Box) {
  const BoundingBox bounds = boundingBox(testing::box(2, 3, 4));
  EXPECT_EQ(bounds.min, Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(bounds.max, Eigen::Vector3d(2, 3, 4));
  EXPECT_EQ(bounds.size(), Eigen::Vector3d(2, 3, 4));
  EXPECT_EQ(bounds.center(), Eigen::Vector3d(1, 1.5, 2));
}

TEST(BoundingBoxTest, Octahedron) {
  const BoundingBox bounds = boundingBox(testing::octahedron(1.5));
  EXPECT_EQ(bounds.min, Eigen::Vector3d(-1.5, -1.5, -1.5));
  EXPECT_EQ(bounds.max, Eigen::Vector3d(1.5, 1.5, 1.5));
  EXPECT_EQ(bounds.center(), Eigen::Vector3d::Zero());
}

TEST(BoundingBoxTest, CylinderStandsOnTheXZPlane) {
  const BoundingBox bounds = boundingBox(testing::cylinder(2, 3, 8));
  EXPECT_EQ(bounds.min.y(), 0.0);
  EXPECT_EQ(bounds.max.y(), 3.0);
  EXPECT_EQ(bounds.max.x(), 2.0);
  EXPECT_EQ(bounds.min.x(), -2.0);
  // The ring reaches ±z at k = 2 and k = 6 up to float rounding of sin.
  EXPECT_NEAR(bounds.max.z(), 2.0, 1e-6);
  EXPECT_NEAR(bounds.min.z(), -2.0, 1e-6);
}

TEST(BoundingBoxTest, SingleVertexIsAPoint) {
  Mesh mesh;
  mesh.positions = {-1.5f, 2.0f, 7.25f};
  const BoundingBox bounds = boundingBox(mesh);
  EXPECT_EQ(bounds.min, Eigen::Vector3d(-1.5, 2.0, 7.25));
  EXPECT_EQ(bounds.max, bounds.min);
  EXPECT_EQ(bounds.size(), Eigen::Vector3d::Zero());
}

TEST(ValidateMeshDataTest, AcceptsEveryTestMesh) {
  // The defective test meshes are defective in topology, not in their arrays.
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    SCOPED_TRACE(name);
    EXPECT_TRUE(validateMeshData(mesh).isOk()) << validateMeshData(mesh).toString();
  }
}

TEST(ValidateMeshDataTest, NanCoordinateNamesTheVertex) {
  Mesh mesh = testing::box(2, 3, 4);
  mesh.positions[3 * 5 + 1] = std::numeric_limits<float>::quiet_NaN();
  const Status status = validateMeshData(mesh);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(status.message(), "vertex 5 has a non-finite coordinate (y = "));
  EXPECT_TRUE(contains(status.message(), "nan)"));
}

TEST(ValidateMeshDataTest, InfiniteCoordinateNamesTheVertex) {
  Mesh mesh = testing::box(2, 3, 4);
  mesh.positions[3 * 3 + 2] = -std::numeric_limits<float>::infinity();
  const Status status = validateMeshData(mesh);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(status.message(), "vertex 3 has a non-finite coordinate (z = -inf)");
}

TEST(ValidateMeshDataTest, NamesTheFirstBadVertex) {
  Mesh mesh = testing::box(2, 3, 4);
  mesh.positions[3 * 6] = std::numeric_limits<float>::infinity();
  mesh.positions[3 * 2 + 2] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(validateMeshData(mesh).message(), "vertex 2 has a non-finite coordinate (z = inf)");
}

TEST(ValidateMeshDataTest, IndexOutOfRangeNamesTheTriangle) {
  Mesh mesh = testing::box(2, 3, 4);
  mesh.indices[3 * 7 + 1] = 8;  // the box has vertices 0..7
  const Status status = validateMeshData(mesh);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(status.message(), "triangle 7 has vertex index 8 out of range (mesh has 8 vertices)");
}

TEST(ValidateMeshDataTest, PositionsNotAMultipleOfThree) {
  Mesh mesh = testing::unitTetrahedron();
  mesh.positions.push_back(0.0f);
  const Status status = validateMeshData(mesh);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(status.message(), "positions has 13 floats, not a multiple of 3");
}

TEST(ValidateMeshDataTest, IndicesNotAMultipleOfThree) {
  Mesh mesh = testing::unitTetrahedron();
  mesh.indices.pop_back();
  const Status status = validateMeshData(mesh);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(status.message(), "indices has 11 entries, not a multiple of 3");
}

TEST(ValidateMeshDataTest, NeedsATriangle) {
  Mesh mesh = testing::unitTetrahedron();
  mesh.indices.clear();
  EXPECT_EQ(validateMeshData(mesh).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(validateMeshData(mesh).message(), "mesh has no triangles");
  EXPECT_EQ(validateMeshData(Mesh{}).code(), ErrorCode::kInvalidArgument);
}

TEST(ValidateMeshDataTest, TrianglesWithoutVerticesAreOutOfRange) {
  Mesh mesh;
  mesh.indices = {0, 1, 2};
  EXPECT_EQ(validateMeshData(mesh).message(),
            "triangle 0 has vertex index 0 out of range (mesh has 0 vertices)");
}

}  // namespace
}  // namespace bodyfit
