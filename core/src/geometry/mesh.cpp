#include "bodyfit/mesh.h"

#include <cassert>
#include <cmath>
#include <cstdio>
#include <string>

#include "util/text.h"

namespace bodyfit {
namespace {}  // namespace

Status validateMeshData(const Mesh& mesh) {
  if (mesh.positions.size() % 3 != 0) {
    return Status(
        ErrorCode::kInvalidArgument,
        formatText("positions has %zu floats, not a multiple of 3", mesh.positions.size()));
  }
  if (mesh.indices.size() % 3 != 0) {
    return Status(ErrorCode::kInvalidArgument,
                  formatText("indices has %zu entries, not a multiple of 3", mesh.indices.size()));
  }
  if (mesh.indices.empty()) {
    return Status(ErrorCode::kInvalidArgument, "mesh has no triangles");
  }
  const std::size_t vertexCount = mesh.vertexCount();
  for (std::size_t v = 0; v < vertexCount; ++v) {
    for (int axis = 0; axis < 3; ++axis) {
      const float c = mesh.positions[3 * v + axis];
      if (!std::isfinite(c)) {
        return Status(ErrorCode::kInvalidArgument,
                      formatText("vertex %zu has a non-finite coordinate (%c = %g)", v, "xyz"[axis],
                                 static_cast<double>(c)));
      }
    }
  }
  const std::size_t triangleCount = mesh.triangleCount();
  for (std::size_t t = 0; t < triangleCount; ++t) {
    for (int corner = 0; corner < 3; ++corner) {
      const uint32_t index = mesh.indices[3 * t + corner];
      if (index >= vertexCount) {
        return Status(ErrorCode::kInvalidArgument,
                      formatText("triangle %zu has vertex index %u out of range (mesh has %zu "
                                 "vertices)",
                                 t, static_cast<unsigned>(index), vertexCount));
      }
    }
  }
  return Status::ok();
}

BoundingBox boundingBox(const Mesh& mesh) {
  assert(mesh.vertexCount() > 0 && "boundingBox needs at least one vertex");
  BoundingBox box;
  box.min = box.max = mesh.vertex(0);
  for (std::size_t v = 1; v < mesh.vertexCount(); ++v) {
    const Eigen::Vector3d p = mesh.vertex(v);
    box.min = box.min.cwiseMin(p);
    box.max = box.max.cwiseMax(p);
  }
  return box;
}

double signedVolume(const Mesh& mesh) {
  // Double accumulation: the terms have both signs and are each far larger than the sum (they
  // are tetrahedra from the origin), so float would cancel away most of the digits.
  double sixVolume = 0.0;
  const std::size_t triangleCount = mesh.triangleCount();
  for (std::size_t t = 0; t < triangleCount; ++t) {
    const Eigen::Vector3d a = mesh.vertex(mesh.indices[3 * t]);
    const Eigen::Vector3d b = mesh.vertex(mesh.indices[3 * t + 1]);
    const Eigen::Vector3d c = mesh.vertex(mesh.indices[3 * t + 2]);
    sixVolume += a.dot(b.cross(c));
  }
  return sixVolume / 6.0;
}

}  // namespace bodyfit
