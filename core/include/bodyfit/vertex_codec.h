// meshoptimizer's vertex codec (its format version 0) and index codec (format 1), the entropy
// coders of the packed shape model file (docs/model-format.md). The core calls it only through
// these functions, and each build supplies them: natively Debian's libmeshoptimizer
// (core/src/model/vertex_codec_meshopt.cpp); in the wasm build the npm package's decoder, called
// from the module (wasm/vertex_codec_js.cpp), with no encoder — pages read models, they do not
// write them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace bodyfit::codec {

// Whether encodeVertexBuffer works in this build (false in wasm).
bool canEncodeVertexBuffer();
// The format-0 encoding of `count` vertices of `stride` bytes (a multiple of 4, at most 256).
// Deterministic. Empty when this build cannot encode.
std::vector<uint8_t> encodeVertexBuffer(const uint8_t* vertices, std::size_t count,
                                        std::size_t stride);
// Decodes `count` vertices of `stride` bytes from [src, src + srcBytes) into dst (count · stride
// bytes); false when the bytes are not a valid encoding of that many vertices. Never reads outside
// src or writes outside dst.
bool decodeVertexBuffer(uint8_t* dst, std::size_t count, std::size_t stride, const uint8_t* src,
                        std::size_t srcBytes);

// The format-1 encoding of `count` triangle indices (a multiple of 3) into `vertexCount`
// vertices. Deterministic; empty when this build cannot encode (as canEncodeVertexBuffer).
std::vector<uint8_t> encodeIndexBuffer(const uint32_t* indices, std::size_t count,
                                       std::size_t vertexCount);
// Decodes `count` indices (a multiple of 3) from [src, src + srcBytes) into dst; false when the
// bytes are not a valid encoding of that many. Never reads outside src or writes outside dst; the
// indices themselves are not range-checked (the caller checks them against its vertex count).
bool decodeIndexBuffer(uint32_t* dst, std::size_t count, const uint8_t* src, std::size_t srcBytes);

}  // namespace bodyfit::codec
