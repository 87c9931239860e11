// Small meshes with known answers (volume, Euler characteristic, boundary, defects) for the
// geometry tests. Closed ones are oriented outwards (counter-clockwise seen from outside); Y is
// up, as on the MakeHuman body.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "bodyfit/mesh.h"

namespace bodyfit::testing {

// Corners (0,0,0), (1,0,0), (0,1,0), (0,0,1). Volume 1/6.
Mesh unitTetrahedron();

// [0, sx] × [0, sy] × [0, sz]: 8 vertices, 12 triangles. Volume sx·sy·sz.
Mesh box(double sx, double sy, double sz);

// Vertices at ±r on each axis: 6 vertices, 8 triangles. Volume 4/3·r³.
Mesh octahedron(double r);

// An icosahedron whose triangles are split in four `subdivisions` times, vertices pushed onto the
// sphere of radius r: 10·4^k + 2 vertices, 20·4^k triangles. Convex and inscribed, so
// 4/3·π·d³ < volume < 4/3·π·r³ with d the smallest distance from the centre to a face plane.
Mesh icosphere(double r, int subdivisions);

// Poles at (0, ±r, 0), `rings` − 1 parallels of `segments` vertices: (rings − 1)·segments + 2
// vertices, 2·(rings − 1)·segments triangles. High-valence poles exercise the fan walks.
// Preconditions: rings >= 2, segments >= 3.
Mesh uvSphere(double r, int rings, int segments);

// Axis +Y from y = 0 to y = h, n side segments, caps fanned from a centre vertex: 2n + 2 vertices,
// 4n triangles. Volume exactly that of the n-gon prism, n/2·r²·sin(2π/n)·h. Precondition: n >= 3.
Mesh cylinder(double r, double h, int n);

// Around the Y axis, tube centre radius R, tube radius r < R; `major` × `minor` vertices, twice as
// many triangles, χ = 0. Each tube quad is a planar trapezoid, so the volume is exactly the
// polygon-swept value R·major·sin(2π/major)·(minor/2)·r²·sin(2π/minor).
Mesh torus(double R, double r, int major, int minor);

// A flat nx × ny grid of square cells of side `cell` in z = 0, facing +Z, two triangles a cell:
// (nx + 1)(ny + 1) vertices, 2·nx·ny triangles, 2·(nx + ny) boundary half-edges, χ = 1.
Mesh openGrid(int nx, int ny, double cell);

// Two triangles sharing edge 1–2, the second wound the same way along it (orientation flip).
Mesh inconsistentPair();

// A closed tetrahedron with one face reversed: no boundary, three edges used twice in one
// direction.
Mesh tetrahedronWithFlippedFace();

// Two open two-triangle fans meeting only at vertex 0: edge-manifold, one non-manifold vertex.
Mesh bowtie();

// Two closed tetrahedra sharing only vertex 0: closed and edge-manifold, vertex 0 non-manifold.
Mesh tetrahedraSharingVertex();

// Three triangles on the edge 0–1: one non-manifold edge.
Mesh threeTrianglesOnEdge();

// Two disjoint unit tetrahedra, the second shifted by 3 in x: two components, χ = 4.
Mesh twoTetrahedra();

// The same mesh with every triangle wound the other way.
Mesh reversed(const Mesh& mesh);

// Every mesh above under a stable name, so a test can run an invariant over all of them.
std::vector<std::pair<std::string, Mesh>> allTestMeshes();

}  // namespace bodyfit::testing
