// Plane–mesh intersection by a half-edge walk (docs/method.md §3), and the branch-free orthonormal
// basis of Duff et al., "Building an Orthonormal Basis, Revisited" (JCGT 6(1), 2017).
//
// Every vertex is classified once as above (signed distance >= 0) or below. With a binary side a
// triangle has either no crossing edge or exactly two, one running above → below ("down") and one
// below → above ("up"), however the plane meets it: through a vertex, along an edge, or a
// zero-area triangle. So a loop is a chain of faces, entered by the down half-edge and left by the
// up one, which is well defined without any tolerance. The step face → face(twin(up)) is
// injective (its inverse is face(twin(down))), so a walk either comes back to its first face or
// stops at a missing twin (a boundary or non-manifold edge); it can never cycle elsewhere, and a
// visited-face flag is all the bookkeeping needed.
#include "geometry/plane_cut.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace bodyfit::geometry {
namespace {

constexpr uint32_t kInvalid = HalfedgeMesh::kInvalid;

// Indexed by the face's side mask (bit k set = corner k above): the corner k whose half-edge
// k → k + 1 runs above → below (kDown) and below → above (kUp). Masks 0 and 7 do not cross.
constexpr uint8_t kDown[8] = {0, 0, 1, 1, 2, 0, 2, 0};
constexpr uint8_t kUp[8] = {0, 2, 0, 2, 1, 1, 0, 0};

// Per-thread buffers, so the 11 cuts of a measurement pass allocate nothing proportional to the
// mesh after the first (the wasm build is single-threaded; natively each thread gets its own).
struct Scratch {
  std::vector<double> distance;    // per vertex
  std::vector<uint8_t> above;      // per vertex, 1 if distance >= 0
  std::vector<uint8_t> visited;    // per face
  std::vector<uint32_t> crossing;  // faces with corners on both sides
};

Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

class Cutter {
 public:
  Cutter(const HalfedgeMesh& topology, const Mesh& mesh, const Scratch& s)
      : topology_(topology), mesh_(mesh), distance_(s.distance), above_(s.above) {}

  unsigned mask(uint32_t f) const {
    const uint32_t* corner = mesh_.indices.data() + 3 * f;
    return above_[corner[0]] | above_[corner[1]] << 1 | above_[corner[2]] << 2;
  }
  uint32_t down(uint32_t f) const { return 3 * f + kDown[mask(f)]; }
  uint32_t up(uint32_t f) const { return 3 * f + kUp[mask(f)]; }

  // The crossing on the edge of h. Endpoints are ordered (above, below) whichever way h runs, so
  // both half-edges of an edge give bit-identical points, and dA >= 0 > dB makes dA − dB > 0.
  CutPoint point(uint32_t h) const {
    uint32_t a = topology_.tail(h), b = topology_.tip(h);
    if (!above_[a]) std::swap(a, b);
    const double dA = distance_[a], dB = distance_[b];
    CutPoint p;
    p.a = a;
    p.b = b;
    p.t = std::clamp(dA / (dA - dB), 0.0, 1.0);
    p.position = (1 - p.t) * mesh_.vertex(a) + p.t * mesh_.vertex(b);
    return p;
  }

 private:
  const HalfedgeMesh& topology_;
  const Mesh& mesh_;
  const std::vector<double>& distance_;
  const std::vector<uint8_t>& above_;
};

// A vertex on the plane is crossed by every edge from it to a vertex below, all at t = 0: the
// walk meets it as a run of equal points. Keep one; the gradient is the same (t = 0 puts all of
// it on that vertex) and a zero-length segment has no direction to differentiate.
void dropRepeatedPoints(CutLoop& loop) {
  auto& pts = loop.points;
  auto same = [](const CutPoint& p, const CutPoint& q) { return p.position == q.position; };
  pts.erase(std::unique(pts.begin(), pts.end(), same), pts.end());
  if (loop.closed) {
    while (pts.size() > 1 && same(pts.front(), pts.back())) pts.pop_back();
  }
}

}  // namespace

std::vector<CutLoop> cutLoops(const HalfedgeMesh& topology, const Mesh& mesh, const Plane& plane) {
  assert(topology.faceCount() == mesh.triangleCount());
  assert(topology.vertexCount() == mesh.vertexCount());
  Scratch& s = scratch();
  const std::size_t vertexCount = mesh.vertexCount();
  const uint32_t faceCount = topology.faceCount();
  s.distance.resize(vertexCount);
  s.above.resize(vertexCount);
  s.visited.assign(faceCount, 0);
  // Both passes run once per girth (11 per measurement pass) over the whole mesh (most of
  // measuring's time), so they read through local pointers: through the thread_local buffers the
  // compiler reloaded the buffers' addresses on every iteration. The distance is signedDistance's,
  // term by term, so a vertex on the plane still reads exactly 0.
  {
    const float* p = mesh.positions.data();
    double* distance = s.distance.data();
    uint8_t* above = s.above.data();
    const double nx = plane.normal.x(), ny = plane.normal.y(), nz = plane.normal.z();
    const double ox = plane.origin.x(), oy = plane.origin.y(), oz = plane.origin.z();
    for (std::size_t v = 0; v < vertexCount; ++v, p += 3) {
      const double d = nx * (p[0] - ox) + ny * (p[1] - oy) + nz * (p[2] - oz);
      distance[v] = d;
      above[v] = d >= 0;
    }
  }
  // The faces the plane crosses (side mask neither 0 nor 7), in index order as the walks expect.
  std::vector<uint32_t>& crossing = s.crossing;
  crossing.clear();
  {
    const uint32_t* corner = mesh.indices.data();
    const uint8_t* above = s.above.data();
    for (uint32_t f = 0; f < faceCount; ++f, corner += 3) {
      const unsigned m = above[corner[0]] + above[corner[1]] + above[corner[2]];
      if (m != 0 && m != 3) crossing.push_back(f);
    }
  }

  const Cutter cut(topology, mesh, s);
  std::vector<CutLoop> loops;
  for (const uint32_t f0 : crossing) {
    const unsigned m0 = cut.mask(f0);
    if (s.visited[f0]) continue;
    CutLoop loop;
    loop.closed = false;
    const uint32_t entry = 3 * f0 + kDown[m0];
    loop.points.push_back(cut.point(entry));

    // Forward: leave each face by its up half-edge into the twin's face.
    s.visited[f0] = 1;
    for (uint32_t f = f0;;) {
      const uint32_t exit = cut.up(f);
      const uint32_t twin = topology.twin(exit);
      const uint32_t g = twin == kInvalid ? kInvalid : topology.face(twin);
      if (g == f0) {
        loop.closed = true;
        break;
      }
      loop.points.push_back(cut.point(exit));
      // A visited g other than f0 cannot happen on a consistent twin relation; stopping there as
      // at a boundary keeps even a corrupt one from looping.
      if (g == kInvalid || s.visited[g]) break;
      s.visited[g] = 1;
      f = g;
    }

    // Open: the walk started mid-curve, so walk back from the start to the other boundary and
    // prepend, to return the curve whole and in one direction.
    if (!loop.closed) {
      std::vector<CutPoint> before;
      for (uint32_t h = entry;;) {
        const uint32_t twin = topology.twin(h);
        if (twin == kInvalid) break;
        const uint32_t g = topology.face(twin);
        if (s.visited[g]) break;
        s.visited[g] = 1;
        h = cut.down(g);
        before.push_back(cut.point(h));
      }
      loop.points.insert(loop.points.begin(), before.rbegin(), before.rend());
    }
    dropRepeatedPoints(loop);
    loops.push_back(std::move(loop));
  }
  return loops;
}

void planeBasis(const Eigen::Vector3d& normal, Eigen::Vector3d& u, Eigen::Vector3d& v) {
  const Eigen::Vector3d n = normal.normalized();
  // Duff et al.'s Listing 3: no branch, and |sign + n.z| >= 1, so no division by a small number
  // (the classic "cross with the least-aligned axis" picks a basis that jumps between axes).
  const double sign = std::copysign(1.0, n.z());
  const double a = -1.0 / (sign + n.z());
  const double b = n.x() * n.y() * a;
  u = Eigen::Vector3d(1.0 + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
  v = Eigen::Vector3d(b, sign + n.y() * n.y() * a, -n.y());
}

double closedPolylineLength(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 2) return 0;
  double length = (points.front() - points.back()).norm();
  for (std::size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  return length;
}

}  // namespace bodyfit::geometry
