// A small binary container for one Mesh: how a body travels to the browser without the whole body
// basis (the page's first light is the default body in this format).
//
// Layout, little-endian:
//   0  char[8]  magic "BFMESH\0\0"
//   8  uint32   format version (kMeshCodecVersion)
//   12 uint32   vertex count V
//   16 uint32   triangle count T
//   20 float32  positions[3V]
//   .. uint32   indices[3T]
//   .. uint32   FNV-1a 32 checksum of every byte before it
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit {

inline constexpr uint32_t kMeshCodecVersion = 1;

std::vector<uint8_t> encodeMesh(const Mesh& mesh);

// ModelFormat on a wrong magic, a size that disagrees with the counts, a bad checksum, an index out
// of range or a non-finite coordinate; ModelVersion on another format version.
Result<Mesh> decodeMesh(const uint8_t* data, std::size_t size);

// FNV-1a, 32 bit: a cheap corruption check shared by bodyfit's binary formats (not security).
uint32_t fnv1a32(const uint8_t* data, std::size_t size, uint32_t seed = 2166136261u);

}  // namespace bodyfit
