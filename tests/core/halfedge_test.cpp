#include "bodyfit/halfedge.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/test_meshes.h"

namespace bodyfit {
namespace {

constexpr uint32_t kInvalid = HalfedgeMesh::kInvalid;

::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}

HalfedgeMesh buildOrDie(const Mesh& mesh) {
  Result<HalfedgeMesh> built = HalfedgeMesh::build(mesh);
  EXPECT_TRUE(built.isOk()) << built.status().toString();
  if (!built.isOk()) return HalfedgeMesh::build(testing::unitTetrahedron()).value();
  return std::move(built).value();
}

// What every test mesh should report, worked out by hand from its construction.
struct Expected {
  uint32_t vertices;
  uint32_t faces;
  std::size_t edges;
  long euler;
  std::size_t boundaryHalfedges;
  std::size_t nonManifoldEdges;
  std::size_t nonManifoldVertices;
  std::size_t components;
  bool valid;
};

const std::map<std::string, Expected>& expectations() {
  static const std::map<std::string, Expected> table = {
      // name                          V    F    E    χ  bnd nmE nmV comps valid
      {"tetrahedron", {4, 4, 6, 2, 0, 0, 0, 1, true}},
      {"box", {8, 12, 18, 2, 0, 0, 0, 1, true}},
      {"octahedron", {6, 8, 12, 2, 0, 0, 0, 1, true}},
      {"icosphere", {162, 320, 480, 2, 0, 0, 0, 1, true}},
      {"uvSphere", {86, 168, 252, 2, 0, 0, 0, 1, true}},
      {"cylinder", {34, 64, 96, 2, 0, 0, 0, 1, true}},
      {"torus", {288, 576, 864, 0, 0, 0, 0, 1, true}},
      {"twoTetrahedra", {8, 8, 12, 4, 0, 0, 0, 2, true}},
      // 4×3 cells: 16 horizontal + 15 vertical + 12 diagonal edges; the rim is 2·(4 + 3) long.
      {"openGrid", {20, 24, 43, 1, 14, 0, 0, 1, false}},
      // The fan walk cannot cross a non-manifold edge, so its end vertices count as well.
      {"inconsistentPair", {4, 2, 5, 1, 4, 1, 2, 1, false}},
      {"tetrahedronWithFlippedFace", {4, 4, 6, 2, 0, 3, 3, 1, false}},
      {"bowtie", {7, 4, 10, 1, 8, 0, 1, 1, false}},
      {"tetrahedraSharingVertex", {7, 8, 12, 3, 0, 0, 1, 1, false}},
      {"threeTrianglesOnEdge", {5, 3, 7, 1, 6, 1, 2, 1, false}},
  };
  return table;
}

TEST(HalfedgeMeshTest, ExpectationsCoverEveryTestMesh) {
  const auto meshes = testing::allTestMeshes();
  EXPECT_EQ(meshes.size(), expectations().size());
  for (const auto& [name, mesh] : meshes) EXPECT_EQ(expectations().count(name), 1u) << name;
}

TEST(HalfedgeMeshTest, NavigatorInvariantsHoldOnEveryHalfedgeOfEveryTestMesh) {
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    SCOPED_TRACE(name);
    const HalfedgeMesh he = buildOrDie(mesh);
    ASSERT_EQ(he.vertexCount(), mesh.vertexCount());
    ASSERT_EQ(he.faceCount(), mesh.triangleCount());
    ASSERT_EQ(he.halfedgeCount(), 3 * he.faceCount());
    std::size_t paired = 0, boundary = 0, nonManifold = 0;
    for (uint32_t h = 0; h < he.halfedgeCount(); ++h) {
      SCOPED_TRACE("halfedge " + std::to_string(h));
      // Corner k of the triangle runs to corner k + 1.
      ASSERT_EQ(he.tip(h), mesh.indices[3 * he.face(h) + (h % 3 + 1) % 3]);
      ASSERT_EQ(he.tail(h), mesh.indices[3 * he.face(h) + h % 3]);
      ASSERT_NE(he.tip(h), he.tail(h));
      ASSERT_EQ(he.next(he.next(he.next(h))), h);
      ASSERT_EQ(he.prev(he.prev(he.prev(h))), h);
      ASSERT_EQ(he.prev(he.next(h)), h);
      ASSERT_EQ(he.next(he.prev(h)), h);
      ASSERT_NE(he.next(h), h);
      ASSERT_EQ(he.face(he.next(h)), he.face(h));
      ASSERT_EQ(he.tail(he.next(h)), he.tip(h));
      const uint32_t t = he.twin(h);
      if (t != kInvalid) {
        ++paired;
        ASSERT_LT(t, he.halfedgeCount());
        ASSERT_NE(t, h);
        ASSERT_EQ(he.twin(t), h);
        ASSERT_EQ(he.tip(t), he.tail(h));
        ASSERT_EQ(he.tail(t), he.tip(h));
        ASSERT_NE(he.face(t), he.face(h));
        ASSERT_FALSE(he.isBoundary(h));
        ASSERT_FALSE(he.isNonManifoldEdge(h));
      } else {
        // An unpaired half-edge is exactly one of the two.
        ASSERT_NE(he.isBoundary(h), he.isNonManifoldEdge(h));
        boundary += he.isBoundary(h) ? 1 : 0;
        nonManifold += he.isNonManifoldEdge(h) ? 1 : 0;
      }
    }
    for (uint32_t f = 0; f < he.faceCount(); ++f) ASSERT_EQ(he.face(he.faceHalfedge(f)), f);

    std::vector<bool> hasFace(he.vertexCount(), false);
    for (uint32_t index : mesh.indices) hasFace[index] = true;
    for (uint32_t v = 0; v < he.vertexCount(); ++v) {
      const uint32_t h = he.vertexHalfedge(v);
      if (!hasFace[v]) {
        EXPECT_EQ(h, kInvalid);
        continue;
      }
      ASSERT_LT(h, he.halfedgeCount());
      EXPECT_EQ(he.tail(h), v);
    }

    EXPECT_EQ(he.boundaryHalfedgeCount(), boundary);
    EXPECT_EQ(he.edgeCount(), paired / 2 + boundary + he.nonManifoldEdgeCount());
    EXPECT_LE(he.nonManifoldEdgeCount(), nonManifold / 2);
    EXPECT_EQ(he.eulerCharacteristic(),
              long(he.vertexCount()) - long(he.edgeCount()) + long(he.faceCount()));
  }
}

TEST(HalfedgeMeshTest, CountsMatchTheKnownAnswers) {
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    SCOPED_TRACE(name);
    const Expected& e = expectations().at(name);
    const HalfedgeMesh he = buildOrDie(mesh);
    EXPECT_EQ(he.vertexCount(), e.vertices);
    EXPECT_EQ(he.faceCount(), e.faces);
    EXPECT_EQ(he.edgeCount(), e.edges);
    EXPECT_EQ(he.eulerCharacteristic(), e.euler);
    EXPECT_EQ(he.boundaryHalfedgeCount(), e.boundaryHalfedges);
    EXPECT_EQ(he.nonManifoldEdgeCount(), e.nonManifoldEdges);
    EXPECT_EQ(he.nonManifoldVertexCount(), e.nonManifoldVertices);
    EXPECT_EQ(he.connectedComponentCount(), e.components);
  }
}

TEST(HalfedgeMeshTest, ValidateIsOkExactlyForTheClosedGoodMeshes) {
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    SCOPED_TRACE(name);
    const HalfedgeMesh he = buildOrDie(mesh);
    const Status status = he.validate();
    if (expectations().at(name).valid) {
      EXPECT_TRUE(status.isOk()) << status.toString();
    } else {
      EXPECT_EQ(status.code(), ErrorCode::kTopology) << status.toString();
      EXPECT_FALSE(status.message().empty());
    }
    // Turning every face over keeps the orientation consistent, only inwards.
    EXPECT_EQ(buildOrDie(testing::reversed(mesh)).validate().code(), status.code());
  }
}

TEST(HalfedgeMeshTest, EulerCharacteristicGivesTheGenus) {
  // χ = 2 − 2g for a closed connected surface.
  for (int level = 0; level <= 4; ++level) {
    EXPECT_EQ(buildOrDie(testing::icosphere(1, level)).eulerCharacteristic(), 2) << level;
  }
  for (int n : {3, 4, 17, 100})
    EXPECT_EQ(buildOrDie(testing::cylinder(1, 1, n)).eulerCharacteristic(), 2);
  for (auto [rings, segments] : std::vector<std::pair<int, int>>{{2, 3}, {3, 4}, {20, 40}}) {
    const HalfedgeMesh he = buildOrDie(testing::uvSphere(1, rings, segments));
    EXPECT_EQ(he.eulerCharacteristic(), 2);
    EXPECT_TRUE(he.validate().isOk()) << he.validate().toString();
  }
  for (auto [major, minor] : std::vector<std::pair<int, int>>{{3, 3}, {8, 5}, {64, 32}}) {
    const HalfedgeMesh he = buildOrDie(testing::torus(3, 1, major, minor));
    EXPECT_EQ(he.eulerCharacteristic(), 0);
    EXPECT_EQ(1 - he.eulerCharacteristic() / 2, 1);  // genus 1
    EXPECT_TRUE(he.validate().isOk()) << he.validate().toString();
  }
}

TEST(HalfedgeMeshTest, OpenGridBoundaryIsOneLoopOfKnownLength) {
  for (auto [nx, ny] : std::vector<std::pair<int, int>>{{1, 1}, {4, 3}, {10, 7}}) {
    SCOPED_TRACE(std::to_string(nx) + " x " + std::to_string(ny));
    const HalfedgeMesh he = buildOrDie(testing::openGrid(nx, ny, 0.5));
    const std::size_t rim = 2 * (nx + ny);
    EXPECT_EQ(he.boundaryHalfedgeCount(), rim);
    EXPECT_EQ(he.eulerCharacteristic(), 1);  // a disk
    EXPECT_EQ(he.nonManifoldVertexCount(), 0u);
    // vertexHalfedge of a rim vertex is its outgoing boundary half-edge, so following it from the
    // tip of each boundary half-edge walks the whole rim.
    uint32_t start = 0;
    while (!he.isBoundary(start)) ++start;
    std::size_t steps = 0;
    uint32_t h = start;
    do {
      h = he.vertexHalfedge(he.tip(h));
      ASSERT_TRUE(he.isBoundary(h));
      ++steps;
    } while (h != start && steps <= rim);
    EXPECT_EQ(steps, rim);
  }
}

TEST(HalfedgeMeshTest, FanWalkFromVertexHalfedgeCoversTheOneRing) {
  const auto neighbourCheck = [](const std::string& name, const Mesh& mesh) {
    SCOPED_TRACE(name);
    const HalfedgeMesh he = buildOrDie(mesh);
    const std::vector<std::vector<uint32_t>> rings = he.vertexNeighbours();
    std::vector<uint32_t> faceCount(he.vertexCount(), 0);
    for (uint32_t index : mesh.indices) ++faceCount[index];
    for (uint32_t v = 0; v < he.vertexCount(); ++v) {
      const uint32_t start = he.vertexHalfedge(v);
      std::set<uint32_t> ring;
      uint32_t faces = 0;
      uint32_t h = start;
      // Counter-clockwise: the next outgoing half-edge is the twin of the incoming one.
      do {
        ++faces;
        ring.insert(he.tip(h));
        ring.insert(he.tail(he.prev(h)));
        h = he.twin(he.prev(h));
      } while (h != kInvalid && h != start && faces <= faceCount[v]);
      EXPECT_EQ(faces, faceCount[v]) << "vertex " << v;
      EXPECT_EQ(std::vector<uint32_t>(ring.begin(), ring.end()), rings[v]) << "vertex " << v;
    }
  };
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    if (expectations().at(name).valid) neighbourCheck(name, mesh);
  }
  neighbourCheck("openGrid", testing::openGrid(5, 4, 1));
}

TEST(HalfedgeMeshTest, VertexNeighboursAreSortedAndSymmetric) {
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    SCOPED_TRACE(name);
    const auto rings = buildOrDie(mesh).vertexNeighbours();
    ASSERT_EQ(rings.size(), mesh.vertexCount());
    for (uint32_t v = 0; v < rings.size(); ++v) {
      EXPECT_TRUE(std::is_sorted(rings[v].begin(), rings[v].end()));
      EXPECT_EQ(std::adjacent_find(rings[v].begin(), rings[v].end()), rings[v].end());
      for (uint32_t w : rings[v]) {
        EXPECT_NE(w, v);
        EXPECT_TRUE(std::binary_search(rings[w].begin(), rings[w].end(), v));
      }
    }
  }
  using Ring = std::vector<uint32_t>;
  EXPECT_EQ(buildOrDie(testing::unitTetrahedron()).vertexNeighbours()[0], (Ring{1, 2, 3}));
  // Box quads are split along their corner-0 diagonals, so vertex 0 meets 3, 5 and 6 as well.
  EXPECT_EQ(buildOrDie(testing::box(1, 1, 1)).vertexNeighbours()[0], (Ring{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(buildOrDie(testing::openGrid(4, 3, 1)).vertexNeighbours()[0], (Ring{1, 5, 6}));
  EXPECT_EQ(buildOrDie(testing::bowtie()).vertexNeighbours()[0], (Ring{1, 2, 3, 4, 5, 6}));
}

TEST(HalfedgeMeshTest, OpenGridIsReportedOpen) {
  const Status status = buildOrDie(testing::openGrid(4, 3, 1)).validate();
  EXPECT_EQ(status.code(), ErrorCode::kTopology);
  EXPECT_EQ(status.message(),
            "mesh is open: 14 boundary half-edges, first from vertex 0 to vertex 1");
}

TEST(HalfedgeMeshTest, BowtieHasOneNonManifoldVertex) {
  const HalfedgeMesh he = buildOrDie(testing::bowtie());
  EXPECT_EQ(he.nonManifoldVertexCount(), 1u);
  EXPECT_EQ(he.nonManifoldEdgeCount(), 0u);
  for (uint32_t h = 0; h < he.halfedgeCount(); ++h) EXPECT_FALSE(he.isNonManifoldEdge(h));
  // It is open as well, and validate reports that first.
  EXPECT_TRUE(contains(he.validate().message(), "mesh is open: 8 boundary half-edges"));
}

TEST(HalfedgeMeshTest, ClosedPinchIsReportedAsANonManifoldVertex) {
  const HalfedgeMesh he = buildOrDie(testing::tetrahedraSharingVertex());
  EXPECT_EQ(he.boundaryHalfedgeCount(), 0u);
  EXPECT_EQ(he.nonManifoldEdgeCount(), 0u);
  EXPECT_EQ(he.nonManifoldVertexCount(), 1u);
  const Status status = he.validate();
  EXPECT_EQ(status.code(), ErrorCode::kTopology);
  EXPECT_EQ(status.message(),
            "mesh is not vertex-manifold: 1 vertex(es) whose faces do not form one fan, first "
            "vertex 0");
}

TEST(HalfedgeMeshTest, ThreeTrianglesOnAnEdgeMakeItNonManifold) {
  const HalfedgeMesh he = buildOrDie(testing::threeTrianglesOnEdge());
  EXPECT_EQ(he.nonManifoldEdgeCount(), 1u);
  for (uint32_t h = 0; h < he.halfedgeCount(); ++h) {
    const bool onSharedEdge =
        std::min(he.tail(h), he.tip(h)) == 0 && std::max(he.tail(h), he.tip(h)) == 1;
    EXPECT_EQ(he.isNonManifoldEdge(h), onSharedEdge) << h;
    if (onSharedEdge) {
      EXPECT_EQ(he.twin(h), kInvalid);
      EXPECT_FALSE(he.isBoundary(h));
    }
  }
  const Status status = he.validate();
  EXPECT_EQ(status.code(), ErrorCode::kTopology);
  EXPECT_EQ(status.message(),
            "mesh is not edge-manifold: 1 edge(s) shared by more than two faces, first between "
            "vertex 0 and vertex 1 (3 faces)");
}

TEST(HalfedgeMeshTest, DuplicatedTriangleIsNonManifold) {
  Mesh mesh = testing::unitTetrahedron();
  mesh.indices.insert(mesh.indices.end(), {1, 2, 3});
  const HalfedgeMesh he = buildOrDie(mesh);
  EXPECT_EQ(he.nonManifoldEdgeCount(), 3u);
  EXPECT_EQ(he.edgeCount(), 6u);
  EXPECT_TRUE(contains(he.validate().message(), "3 edge(s) shared by more than two faces"));
}

TEST(HalfedgeMeshTest, OrientationFlipIsDetected) {
  {
    const HalfedgeMesh he = buildOrDie(testing::inconsistentPair());
    EXPECT_EQ(he.nonManifoldEdgeCount(), 1u);
    // Both uses of edge 1-2 run 1 -> 2.
    for (uint32_t h = 0; h < he.halfedgeCount(); ++h) {
      EXPECT_EQ(he.isNonManifoldEdge(h), he.tail(h) == 1 && he.tip(h) == 2) << h;
    }
    const Status status = he.validate();
    EXPECT_EQ(status.code(), ErrorCode::kTopology);
    EXPECT_EQ(status.message(),
              "mesh is not consistently oriented: 1 edge(s) used twice in the same direction, "
              "first from vertex 1 to vertex 2 (faces 0 and 1)");
  }
  {
    // Closed, so only the orientation is wrong.
    const HalfedgeMesh he = buildOrDie(testing::tetrahedronWithFlippedFace());
    EXPECT_EQ(he.boundaryHalfedgeCount(), 0u);
    EXPECT_EQ(he.nonManifoldEdgeCount(), 3u);
    EXPECT_EQ(he.validate().message(),
              "mesh is not consistently oriented: 3 edge(s) used twice in the same direction, "
              "first from vertex 2 to vertex 1 (faces 0 and 1)");
  }
  {
    // Fixing the pair's winding makes it a clean open mesh.
    Mesh mesh = testing::inconsistentPair();
    std::swap(mesh.indices[3], mesh.indices[5]);  // (1, 2, 3) -> (3, 2, 1)
    const HalfedgeMesh he = buildOrDie(mesh);
    EXPECT_EQ(he.nonManifoldEdgeCount(), 0u);
    EXPECT_EQ(he.nonManifoldVertexCount(), 0u);
    EXPECT_EQ(he.boundaryHalfedgeCount(), 4u);
  }
}

TEST(HalfedgeMeshTest, ComponentsCountOnlyVerticesWithFaces) {
  EXPECT_EQ(buildOrDie(testing::twoTetrahedra()).connectedComponentCount(), 2u);
  Mesh threeParts = testing::twoTetrahedra();
  const Mesh grid = testing::openGrid(2, 2, 1);
  const auto offset = static_cast<uint32_t>(threeParts.vertexCount());
  threeParts.positions.insert(threeParts.positions.end(), grid.positions.begin(),
                              grid.positions.end());
  for (uint32_t index : grid.indices) threeParts.indices.push_back(index + offset);
  EXPECT_EQ(buildOrDie(threeParts).connectedComponentCount(), 3u);

  Mesh withIsolated = testing::unitTetrahedron();
  withIsolated.positions.insert(withIsolated.positions.end(), {5.0f, 5.0f, 5.0f});
  const HalfedgeMesh he = buildOrDie(withIsolated);
  EXPECT_EQ(he.connectedComponentCount(), 1u);
  EXPECT_EQ(he.vertexHalfedge(4), kInvalid);
  EXPECT_TRUE(he.vertexNeighbours()[4].empty());
  EXPECT_EQ(he.eulerCharacteristic(), 3);  // V counts every vertex, isolated or not
  EXPECT_TRUE(he.validate().isOk());
}

TEST(HalfedgeMeshTest, BuildRejectsMalformedArraysAndDegenerateTriangles) {
  Mesh nan = testing::box(1, 1, 1);
  nan.positions[4] = std::numeric_limits<float>::quiet_NaN();
  const Result<HalfedgeMesh> fromNan = HalfedgeMesh::build(nan);
  EXPECT_EQ(fromNan.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(fromNan.status().message(), "vertex 1"));

  Mesh degenerate = testing::unitTetrahedron();
  degenerate.indices[4] = degenerate.indices[3];  // triangle 1 becomes (0, 0, 1)
  const Result<HalfedgeMesh> fromDegenerate = HalfedgeMesh::build(degenerate);
  EXPECT_EQ(fromDegenerate.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(fromDegenerate.status().message(), "triangle 1 is degenerate: it repeats vertex 0");

  EXPECT_EQ(HalfedgeMesh::build(Mesh{}).status().code(), ErrorCode::kInvalidArgument);
}

TEST(HalfedgeMeshTest, BodySizedMeshesAreClosedAndManifold) {
  // About the MakeHuman body's 13,380 vertices / 26,756 triangles.
  const Mesh sphere = testing::uvSphere(1000, 116, 116);
  ASSERT_EQ(sphere.vertexCount(), 13342u);
  const HalfedgeMesh he = buildOrDie(sphere);
  EXPECT_TRUE(he.validate().isOk()) << he.validate().toString();
  EXPECT_EQ(he.eulerCharacteristic(), 2);
  EXPECT_EQ(he.connectedComponentCount(), 1u);

  const HalfedgeMesh fine = buildOrDie(testing::icosphere(1, 5));
  EXPECT_EQ(fine.vertexCount(), 10242u);
  EXPECT_TRUE(fine.validate().isOk()) << fine.validate().toString();
  EXPECT_EQ(fine.eulerCharacteristic(), 2);
}

}  // namespace
}  // namespace bodyfit
