// Wavefront OBJ reading and writing for the native tools and tests (never linked into the core or
// the wasm module: the core does no file I/O).
#pragma once

#include <string>

#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit::io {

// Reads the positions and faces of an OBJ file; normals, texture coordinates, groups and materials
// are ignored. Polygons are triangulated (quads along their shorter diagonal, larger polygons as a
// fan, so those are assumed convex). Errors: kIo naming `path` if it cannot be opened or read;
// kModelFormat naming `path` if it does not parse, has no faces, refers to a missing vertex or
// holds a non-finite coordinate.
Result<Mesh> readObj(const std::string& path);

// Writes `mesh` as "v x y z" lines (%.9g, so every float reads back bit-exactly) and 1-based
// "f a b c" lines, preceded by `headerComment` as "# " lines when it is not empty.
// Errors: InvalidArgument if validateMeshData rejects the mesh, kIo if the file cannot be written.
Status writeObj(const std::string& path, const Mesh& mesh, const std::string& headerComment = "");

// The text writeObj writes. Precondition: validateMeshData(mesh) is Ok.
std::string toObjString(const Mesh& mesh, const std::string& headerComment);

}  // namespace bodyfit::io
