// The codecs of native builds: Debian's libmeshoptimizer (libmeshoptimizer-dev), pinned to the
// vertex codec's format version 0 and the index codec's version 1, which every decoder of the
// library and of its npm package reads.
#include <meshoptimizer.h>

#include "bodyfit/vertex_codec.h"

namespace bodyfit::codec {

bool canEncodeVertexBuffer() { return true; }

std::vector<uint8_t> encodeVertexBuffer(const uint8_t* vertices, std::size_t count,
                                        std::size_t stride) {
  meshopt_encodeVertexVersion(0);
  std::vector<uint8_t> out(meshopt_encodeVertexBufferBound(count, stride));
  out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), vertices, count, stride));
  return out;
}

bool decodeVertexBuffer(uint8_t* dst, std::size_t count, std::size_t stride, const uint8_t* src,
                        std::size_t srcBytes) {
  return meshopt_decodeVertexBuffer(dst, count, stride, src, srcBytes) == 0;
}

std::vector<uint8_t> encodeIndexBuffer(const uint32_t* indices, std::size_t count,
                                       std::size_t vertexCount) {
  meshopt_encodeIndexVersion(1);
  std::vector<uint8_t> out(meshopt_encodeIndexBufferBound(count, vertexCount));
  out.resize(meshopt_encodeIndexBuffer(out.data(), out.size(), indices, count));
  return out;
}

bool decodeIndexBuffer(uint32_t* dst, std::size_t count, const uint8_t* src, std::size_t srcBytes) {
  return meshopt_decodeIndexBuffer(dst, count, sizeof(uint32_t), src, srcBytes) == 0;
}

}  // namespace bodyfit::codec
