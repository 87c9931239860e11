#include "core/test_meshes.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>

namespace bodyfit::testing {
namespace {

constexpr double kPi = 3.14159265358979323846;

class MeshBuilder {
 public:
  uint32_t vertex(double x, double y, double z) {
    mesh_.positions.insert(mesh_.positions.end(),
                           {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
    return static_cast<uint32_t>(mesh_.vertexCount() - 1);
  }
  void triangle(uint32_t a, uint32_t b, uint32_t c) {
    mesh_.indices.insert(mesh_.indices.end(), {a, b, c});
  }
  // Corners in counter-clockwise order, split along a–c.
  void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
    triangle(a, b, c);
    triangle(a, c, d);
  }
  Mesh take() { return std::move(mesh_); }

 private:
  Mesh mesh_;
};

// Appends `part` to `mesh`, renumbering its indices.
void append(Mesh& mesh, const Mesh& part) {
  const auto offset = static_cast<uint32_t>(mesh.vertexCount());
  mesh.positions.insert(mesh.positions.end(), part.positions.begin(), part.positions.end());
  for (uint32_t index : part.indices) mesh.indices.push_back(index + offset);
}

}  // namespace

Mesh unitTetrahedron() {
  MeshBuilder b;
  b.vertex(0, 0, 0);
  b.vertex(1, 0, 0);
  b.vertex(0, 1, 0);
  b.vertex(0, 0, 1);
  b.triangle(1, 2, 3);
  b.triangle(0, 2, 1);
  b.triangle(0, 1, 3);
  b.triangle(0, 3, 2);
  return b.take();
}

Mesh box(double sx, double sy, double sz) {
  MeshBuilder b;
  // Vertex i has corner bits x = i & 1, y = i & 2, z = i & 4.
  for (int i = 0; i < 8; ++i) b.vertex((i & 1) ? sx : 0, (i & 2) ? sy : 0, (i & 4) ? sz : 0);
  b.quad(0, 4, 6, 2);  // -x
  b.quad(1, 3, 7, 5);  // +x
  b.quad(0, 1, 5, 4);  // -y
  b.quad(2, 6, 7, 3);  // +y
  b.quad(0, 2, 3, 1);  // -z
  b.quad(4, 5, 7, 6);  // +z
  return b.take();
}

Mesh octahedron(double r) {
  MeshBuilder b;
  // 0: +x, 1: -x, 2: +y, 3: -y, 4: +z, 5: -z.
  b.vertex(r, 0, 0);
  b.vertex(-r, 0, 0);
  b.vertex(0, r, 0);
  b.vertex(0, -r, 0);
  b.vertex(0, 0, r);
  b.vertex(0, 0, -r);
  for (int octant = 0; octant < 8; ++octant) {
    const int sx = (octant & 1) ? -1 : 1;
    const int sy = (octant & 2) ? -1 : 1;
    const int sz = (octant & 4) ? -1 : 1;
    const uint32_t x = sx > 0 ? 0 : 1;
    const uint32_t y = sy > 0 ? 2 : 3;
    const uint32_t z = sz > 0 ? 4 : 5;
    // (x, y, z) faces the +++ octant; each mirrored axis reverses the winding.
    if (sx * sy * sz > 0) {
      b.triangle(x, y, z);
    } else {
      b.triangle(x, z, y);
    }
  }
  return b.take();
}

Mesh icosphere(double r, int subdivisions) {
  assert(subdivisions >= 0);
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> points = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                         {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                         {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<uint32_t> faces = {0, 11, 5,  0, 5,  1, 0, 1, 7, 0, 7,  10, 0, 10, 11, 1, 5, 9, 5, 11,
                                 4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3,  9,  4, 3,  4,  2, 3, 2, 6, 3,
                                 6, 8,  3,  8, 9,  4, 9, 5, 2, 4, 11, 6,  2, 10, 8,  6, 7, 9, 8, 1};
  for (Eigen::Vector3d& p : points) p.normalize();
  for (int level = 0; level < subdivisions; ++level) {
    // Shared edges must get one midpoint, or the result would not be closed.
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoints;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      const auto found = midpoints.find(key);
      if (found != midpoints.end()) return found->second;
      points.push_back((points[a] + points[b]).normalized());
      const auto index = static_cast<uint32_t>(points.size() - 1);
      midpoints.emplace(key, index);
      return index;
    };
    std::vector<uint32_t> finer;
    finer.reserve(4 * faces.size());
    for (std::size_t f = 0; f < faces.size(); f += 3) {
      const uint32_t a = faces[f], b = faces[f + 1], c = faces[f + 2];
      const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      finer.insert(finer.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    faces = std::move(finer);
  }
  MeshBuilder b;
  for (const Eigen::Vector3d& p : points) b.vertex(r * p.x(), r * p.y(), r * p.z());
  for (std::size_t f = 0; f < faces.size(); f += 3)
    b.triangle(faces[f], faces[f + 1], faces[f + 2]);
  return b.take();
}

Mesh uvSphere(double r, int rings, int segments) {
  assert(rings >= 2 && segments >= 3);
  MeshBuilder b;
  // Polar angle θ from +Y, azimuth φ from +X towards +Z.
  const uint32_t north = b.vertex(0, r, 0);
  for (int i = 1; i < rings; ++i) {
    const double theta = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      b.vertex(r * std::sin(theta) * std::cos(phi), r * std::cos(theta),
               r * std::sin(theta) * std::sin(phi));
    }
  }
  const uint32_t south = b.vertex(0, -r, 0);
  auto ring = [&](int i, int j) {
    return static_cast<uint32_t>(1 + (i - 1) * segments + j % segments);
  };
  for (int j = 0; j < segments; ++j) {
    b.triangle(north, ring(1, j + 1), ring(1, j));
    for (int i = 1; i + 1 < rings; ++i)
      b.quad(ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j));
    b.triangle(ring(rings - 1, j), ring(rings - 1, j + 1), south);
  }
  return b.take();
}

Mesh cylinder(double r, double h, int n) {
  assert(n >= 3);
  MeshBuilder b;
  for (int k = 0; k < n; ++k) {
    const double phi = 2 * kPi * k / n;
    b.vertex(r * std::cos(phi), 0, r * std::sin(phi));
  }
  for (int k = 0; k < n; ++k) {
    const double phi = 2 * kPi * k / n;
    b.vertex(r * std::cos(phi), h, r * std::sin(phi));
  }
  const uint32_t bottomCentre = b.vertex(0, 0, 0);
  const uint32_t topCentre = b.vertex(0, h, 0);
  auto bottom = [n](int k) { return static_cast<uint32_t>(k % n); };
  auto top = [n](int k) { return static_cast<uint32_t>(n + k % n); };
  for (int k = 0; k < n; ++k) {
    b.quad(top(k), top(k + 1), bottom(k + 1), bottom(k));
    b.triangle(topCentre, top(k + 1), top(k));
    b.triangle(bottom(k), bottom(k + 1), bottomCentre);
  }
  return b.take();
}

Mesh torus(double R, double r, int major, int minor) {
  assert(r < R && major >= 3 && minor >= 3);
  MeshBuilder b;
  for (int i = 0; i < major; ++i) {
    const double u = 2 * kPi * i / major;
    for (int j = 0; j < minor; ++j) {
      const double v = 2 * kPi * j / minor;
      const double rho = R + r * std::cos(v);
      b.vertex(rho * std::cos(u), r * std::sin(v), rho * std::sin(u));
    }
  }
  auto at = [&](int i, int j) { return static_cast<uint32_t>((i % major) * minor + j % minor); };
  for (int i = 0; i < major; ++i) {
    for (int j = 0; j < minor; ++j) b.quad(at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
  }
  return b.take();
}

Mesh openGrid(int nx, int ny, double cell) {
  assert(nx >= 1 && ny >= 1);
  MeshBuilder b;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) b.vertex(i * cell, j * cell, 0);
  }
  auto at = [nx](int i, int j) { return static_cast<uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) b.quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  }
  return b.take();
}

Mesh inconsistentPair() {
  MeshBuilder b;
  b.vertex(0, 0, 0);
  b.vertex(1, 0, 0);
  b.vertex(0, 1, 0);
  b.vertex(1, 1, 0);
  b.triangle(0, 1, 2);  // runs 1 -> 2
  b.triangle(1, 2, 3);  // runs 1 -> 2 as well: a consistent neighbour would be (3, 2, 1)
  return b.take();
}

Mesh tetrahedronWithFlippedFace() {
  Mesh mesh = unitTetrahedron();
  std::swap(mesh.indices[1], mesh.indices[2]);
  return mesh;
}

Mesh bowtie() {
  MeshBuilder b;
  b.vertex(0, 0, 0);
  b.vertex(1, 0, 0);
  b.vertex(1, 1, 0);
  b.vertex(0, 1, 0);
  b.vertex(-1, 0, 0);
  b.vertex(-1, -1, 0);
  b.vertex(0, -1, 0);
  b.triangle(0, 1, 2);
  b.triangle(0, 2, 3);
  b.triangle(0, 4, 5);
  b.triangle(0, 5, 6);
  return b.take();
}

Mesh tetrahedraSharingVertex() {
  Mesh mesh = unitTetrahedron();
  // The second is the first mirrored through the origin; mirroring reverses winding, so each of
  // its faces is written reversed to stay outward.
  MeshBuilder b;
  b.vertex(-1, 0, 0);
  b.vertex(0, -1, 0);
  b.vertex(0, 0, -1);
  Mesh second = b.take();
  append(mesh, second);
  mesh.indices.insert(mesh.indices.end(), {4, 6, 5, 0, 4, 5, 0, 6, 4, 0, 5, 6});
  return mesh;
}

Mesh threeTrianglesOnEdge() {
  MeshBuilder b;
  b.vertex(0, 0, 0);
  b.vertex(1, 0, 0);
  b.vertex(0.5, 1, 0);
  b.vertex(0.5, -1, 0);
  b.vertex(0.5, 0, 1);
  b.triangle(0, 1, 2);
  b.triangle(1, 0, 3);
  b.triangle(0, 1, 4);
  return b.take();
}

Mesh twoTetrahedra() {
  Mesh mesh = unitTetrahedron();
  Mesh second = unitTetrahedron();
  for (std::size_t v = 0; v < second.vertexCount(); ++v) second.positions[3 * v] += 3.0f;
  append(mesh, second);
  return mesh;
}

Mesh reversed(const Mesh& mesh) {
  Mesh result = mesh;
  for (std::size_t t = 0; t < result.triangleCount(); ++t) {
    std::swap(result.indices[3 * t + 1], result.indices[3 * t + 2]);
  }
  return result;
}

std::vector<std::pair<std::string, Mesh>> allTestMeshes() {
  return {
      {"tetrahedron", unitTetrahedron()},
      {"box", box(2, 3, 4)},
      {"octahedron", octahedron(1.5)},
      {"icosphere", icosphere(1, 2)},
      {"uvSphere", uvSphere(1, 8, 12)},
      {"cylinder", cylinder(1, 2, 16)},
      {"torus", torus(3, 1, 24, 12)},
      {"twoTetrahedra", twoTetrahedra()},
      {"openGrid", openGrid(4, 3, 1)},
      {"inconsistentPair", inconsistentPair()},
      {"tetrahedronWithFlippedFace", tetrahedronWithFlippedFace()},
      {"bowtie", bowtie()},
      {"tetrahedraSharingVertex", tetrahedraSharingVertex()},
      {"threeTrianglesOnEdge", threeTrianglesOnEdge()},
  };
}

}  // namespace bodyfit::testing
