#include "io/obj_io.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <utility>
#include <vector>

#define TINYOBJLOADER_IMPLEMENTATION
#include <tiny_obj_loader.h>

namespace bodyfit::io {
namespace {

Status ioError(const std::string& what, const std::string& path, int error) {
  std::string message = what + " " + path;
  if (error != 0) message += std::string(": ") + std::strerror(error);
  return Status(ErrorCode::kIo, message);
}

Status formatError(const std::string& path, const std::string& what) {
  return Status(ErrorCode::kModelFormat, path + ": " + what);
}

double squaredDistance(const std::vector<tinyobj::real_t>& v, int a, int b) {
  double sum = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double d = double(v[3 * std::size_t(a) + axis]) - double(v[3 * std::size_t(b) + axis]);
    sum += d * d;
  }
  return sum;
}

}  // namespace

Result<Mesh> readObj(const std::string& path) {
  // stdio rather than ifstream: a directory opens fine and libstdc++ reports its read error by
  // throwing from inside the stream buffer, where ferror gives a plain errno.
  errno = 0;
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return ioError("cannot open", path, errno);
  std::string text;
  char buffer[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, file)) > 0) text.append(buffer, n);
  const bool readFailed = std::ferror(file) != 0;
  const int readErrno = errno;
  std::fclose(file);
  if (readFailed) return ioError("cannot read", path, readErrno);

  // We triangulate ourselves: tinyobjloader's triangulator silently drops quads with a bad index
  // and reads out of bounds on larger polygons, and a dropped face must be an error here, not a
  // hole.
  tinyobj::ObjReaderConfig config;
  config.triangulate = false;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  // ParseFromString ignores mtllib: materials are irrelevant to geometry and may be missing.
  if (!reader.ParseFromString(text, "", config)) {
    std::string why = reader.Error();
    while (!why.empty() && (why.back() == '\n' || why.back() == '.')) why.pop_back();
    return formatError(path, "does not parse as OBJ (" + why + ")");
  }

  const std::vector<tinyobj::real_t>& vertices = reader.GetAttrib().vertices;
  const std::size_t vertexCount = vertices.size() / 3;
  Mesh mesh;
  mesh.positions.assign(vertices.begin(), vertices.begin() + 3 * vertexCount);

  std::size_t faceNumber = 0;  // across all shapes, in file order, for messages
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const std::vector<tinyobj::index_t>& indices = shape.mesh.indices;
    std::size_t offset = 0;
    for (const unsigned char cornerCount : shape.mesh.num_face_vertices) {
      std::vector<int> face(cornerCount);
      for (std::size_t c = 0; c < cornerCount; ++c) {
        face[c] = indices[offset + c].vertex_index;
        if (face[c] < 0 || std::size_t(face[c]) >= vertexCount) {
          // tinyobjloader has made the index 0-based; report it as written in the file.
          return formatError(path, "face " + std::to_string(faceNumber) + " refers to vertex " +
                                       std::to_string(long(face[c]) + 1) + ", but the file has " +
                                       std::to_string(vertexCount) + " vertices");
        }
      }
      offset += cornerCount;
      ++faceNumber;
      auto emit = [&mesh, &face](int a, int b, int c) {
        mesh.indices.insert(mesh.indices.end(),
                            {uint32_t(face[a]), uint32_t(face[b]), uint32_t(face[c])});
      };
      if (cornerCount == 4 && squaredDistance(vertices, face[1], face[3]) <
                                  squaredDistance(vertices, face[0], face[2])) {
        emit(0, 1, 3);
        emit(1, 2, 3);
      } else {
        for (int c = 1; c + 1 < cornerCount; ++c) emit(0, c, c + 1);
      }
    }
  }
  if (mesh.indices.empty()) return formatError(path, "has no faces");
  const Status valid = validateMeshData(mesh);
  if (!valid.isOk()) return formatError(path, valid.message());
  return mesh;
}

std::string toObjString(const Mesh& mesh, const std::string& headerComment) {
  std::string out;
  out.reserve(40 * mesh.vertexCount() + 24 * mesh.triangleCount() + headerComment.size() + 64);
  if (!headerComment.empty()) {
    std::size_t begin = 0;
    while (begin <= headerComment.size()) {
      std::size_t end = headerComment.find('\n', begin);
      if (end == std::string::npos) end = headerComment.size();
      out += "# ";
      out.append(headerComment, begin, end - begin);
      out += '\n';
      begin = end + 1;
    }
  }
  char line[128];
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    // 9 significant digits are FLT_DECIMAL_DIG: enough for every float to read back unchanged.
    const int n =
        std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", double(mesh.positions[3 * v]),
                      double(mesh.positions[3 * v + 1]), double(mesh.positions[3 * v + 2]));
    out.append(line, std::size_t(n));
  }
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    const int n = std::snprintf(line, sizeof line, "f %lu %lu %lu\n",
                                static_cast<unsigned long>(mesh.indices[3 * t]) + 1,
                                static_cast<unsigned long>(mesh.indices[3 * t + 1]) + 1,
                                static_cast<unsigned long>(mesh.indices[3 * t + 2]) + 1);
    out.append(line, std::size_t(n));
  }
  return out;
}

Status writeObj(const std::string& path, const Mesh& mesh, const std::string& headerComment) {
  BODYFIT_RETURN_IF_ERROR(validateMeshData(mesh));
  const std::string text = toObjString(mesh, headerComment);
  errno = 0;
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) return ioError("cannot open for writing", path, errno);
  file.write(text.data(), static_cast<std::streamsize>(text.size()));
  file.close();
  if (!file) return ioError("cannot write", path, errno);
  return Status::ok();
}

}  // namespace bodyfit::io
