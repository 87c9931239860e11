// The vertex codec of native builds: Debian's libmeshoptimizer (libmeshoptimizer-dev), pinned to
// its format version 0, which every decoder of the library and of its npm package reads.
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

}  // namespace bodyfit::codec
