#include "bodyfit/mesh_codec.h"

#include <cstring>
#include <string>

#include "io/byte_io.h"

namespace bodyfit {
namespace {
constexpr char kMagic[8] = {'B', 'F', 'M', 'E', 'S', 'H', 0, 0};
constexpr std::size_t kHeaderBytes = 20;

Status formatError(const std::string& what) {
  return Status(ErrorCode::kModelFormat, "mesh bytes: " + what);
}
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
  w.putBytes(kMagic, sizeof kMagic);
  w.put(kMeshCodecVersion);
  w.put(static_cast<uint32_t>(mesh.vertexCount()));
  w.put(static_cast<uint32_t>(mesh.triangleCount()));
  w.putArray(mesh.positions);
  w.putArray(mesh.indices);
  w.put(fnv1a32(w.bytes().data(), w.size()));
  return std::move(w.bytes());
}

Result<Mesh> decodeMesh(const uint8_t* data, std::size_t size) {
  if (data == nullptr || size < kHeaderBytes + 4)
    return formatError("truncated (" + std::to_string(size) + " bytes; a header is " +
                       std::to_string(kHeaderBytes + 4) + ")");
  if (std::memcmp(data, kMagic, sizeof kMagic) != 0) return formatError("wrong magic");
  io::ByteReader r(data + sizeof kMagic, size - sizeof kMagic);
  uint32_t version = 0, vertexCount = 0, triangleCount = 0;
  r.get(version);
  if (version != kMeshCodecVersion)
    return Status(ErrorCode::kModelVersion, "mesh bytes: format version " +
                                                std::to_string(version) + ", this build reads " +
                                                std::to_string(kMeshCodecVersion));
  r.get(vertexCount);
  r.get(triangleCount);
  const uint64_t expected = kHeaderBytes + 12ull * vertexCount + 12ull * triangleCount + 4;
  if (expected != size)
    return formatError("size " + std::to_string(size) + " bytes, but " +
                       std::to_string(vertexCount) + " vertices and " +
                       std::to_string(triangleCount) + " triangles need " +
                       std::to_string(expected));
  uint32_t stored = 0;
  std::memcpy(&stored, data + size - 4, 4);
  if (stored != fnv1a32(data, size - 4)) return formatError("checksum mismatch (corrupt bytes)");
  Mesh mesh;
  r.getArray(3ull * vertexCount, mesh.positions);
  r.getArray(3ull * triangleCount, mesh.indices);
  Status valid = validateMeshData(mesh);
  if (!valid.isOk()) return formatError(valid.message());
  return mesh;
}

}  // namespace bodyfit
