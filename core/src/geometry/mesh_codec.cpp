#include "bodyfit/mesh_codec.h"

#include <string>

#include "io/byte_io.h"

namespace bodyfit {
namespace {
constexpr char kMagic[8] = {'B', 'F', 'M', 'E', 'S', 'H', 0, 0};
constexpr io::ContainerFormat kFormat = {"mesh bytes", "a bodyfit mesh", kMagic, kMeshCodecVersion};
constexpr std::size_t kHeaderBytes = 20;
}  // namespace

uint32_t fnv1a32(const uint8_t* data, std::size_t size, uint32_t seed) {
  uint32_t h = seed;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= data[i];
    h *= 16777619u;
  }
  return h;
}

std::vector<uint8_t> encodeMesh(const Mesh& mesh) {
  io::ByteWriter w;
  w.putMagicAndVersion(kFormat);
  w.put(static_cast<uint32_t>(mesh.vertexCount()));
  w.put(static_cast<uint32_t>(mesh.triangleCount()));
  w.putArray(mesh.positions);
  w.putArray(mesh.indices);
  return w.finishWithChecksum();
}

Result<Mesh> decodeMesh(const uint8_t* data, std::size_t size) {
  BODYFIT_ASSIGN_OR_RETURN(io::ByteReader r, io::openContainer(data, size, kFormat));
  uint32_t vertexCount = 0, triangleCount = 0;
  if (!r.get(vertexCount) || !r.get(triangleCount))
    return io::formatError(kFormat, "truncated (" + std::to_string(size) + " bytes; a header is " +
                                        std::to_string(kHeaderBytes + 4) + ")");
  const uint64_t expected = kHeaderBytes + 12ull * vertexCount + 12ull * triangleCount + 4;
  if (expected != size)
    return io::formatError(kFormat, "size " + std::to_string(size) + " bytes, but " +
                                        std::to_string(vertexCount) + " vertices and " +
                                        std::to_string(triangleCount) + " triangles need " +
                                        std::to_string(expected));
  if (!io::checksumMatches(data, size))
    return io::formatError(kFormat, "checksum mismatch (corrupt bytes)");
  Mesh mesh;
  r.getArray(3ull * vertexCount, mesh.positions);
  r.getArray(3ull * triangleCount, mesh.indices);
  Status valid = validateMeshData(mesh);
  if (!valid.isOk()) return io::formatError(kFormat, valid.message());
  return mesh;
}

}  // namespace bodyfit
