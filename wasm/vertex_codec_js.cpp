// The codecs of the wasm build (bodyfit/vertex_codec.h): the decoders of the npm package
// meshoptimizer, which wasm/src/index.js installs on the module as `meshoptDecodeVertexBuffer` and
// `meshoptDecodeIndexBuffer` (MeshoptDecoder's, once ready) before any model is loaded. Debian
// ships meshoptimizer as a compiled library only, so its C++ cannot be built into this module; the
// npm decoder is the same codec, maintained with the library, and runs as its own small wasm (SIMD
// when the browser has it). There is no encoder here: pages read models, they do not write them.
#include <emscripten.h>

#include "bodyfit/vertex_codec.h"

// 0 on success; 1 when the decoder rejects the bytes; 2 when no decoder was installed.
// The body is JavaScript.
// clang-format off
EM_JS(int, bodyfit_js_decode_vertex_buffer,
      (uint8_t * dst, size_t count, size_t stride, const uint8_t* src, size_t srcBytes), {
        const decode = Module["meshoptDecodeVertexBuffer"];
        if (typeof decode != "function") return 2;
        try {
          const target = new Uint8Array(count * stride);
          decode(target, count, stride, HEAPU8.subarray(src, src + srcBytes));
          HEAPU8.set(target, dst);
          return 0;
        } catch (e) {
          return 1;
        }
      });
// The same for the index codec (`meshoptDecodeIndexBuffer`: MeshoptDecoder.decodeIndexBuffer).
EM_JS(int, bodyfit_js_decode_index_buffer,
      (uint32_t * dst, size_t count, const uint8_t* src, size_t srcBytes), {
        const decode = Module["meshoptDecodeIndexBuffer"];
        if (typeof decode != "function") return 2;
        try {
          const target = new Uint8Array(count * 4);
          decode(target, count, 4, HEAPU8.subarray(src, src + srcBytes));
          HEAPU8.set(target, dst);
          return 0;
        } catch (e) {
          return 1;
        }
      });
// clang-format on

namespace bodyfit::codec {

bool canEncodeVertexBuffer() { return false; }

std::vector<uint8_t> encodeVertexBuffer(const uint8_t*, std::size_t, std::size_t) { return {}; }

bool decodeVertexBuffer(uint8_t* dst, std::size_t count, std::size_t stride, const uint8_t* src,
                        std::size_t srcBytes) {
  return bodyfit_js_decode_vertex_buffer(dst, count, stride, src, srcBytes) == 0;
}

std::vector<uint8_t> encodeIndexBuffer(const uint32_t*, std::size_t, std::size_t) { return {}; }

bool decodeIndexBuffer(uint32_t* dst, std::size_t count, const uint8_t* src, std::size_t srcBytes) {
  return bodyfit_js_decode_index_buffer(dst, count, src, srcBytes) == 0;
}

}  // namespace bodyfit::codec
