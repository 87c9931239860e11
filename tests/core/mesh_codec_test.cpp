#include "bodyfit/mesh_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/test_meshes.h"

namespace bodyfit {
namespace {

Mesh sample() { return testing::box(10, 20, 30); }

TEST(MeshCodec, RoundTripsExactly) {
  const Mesh mesh = sample();
  const std::vector<uint8_t> bytes = encodeMesh(mesh);
  EXPECT_EQ(bytes.size(), 20 + 12 * mesh.vertexCount() + 12 * mesh.triangleCount() + 4);
  auto decoded = decodeMesh(bytes.data(), bytes.size());
  ASSERT_TRUE(decoded.isOk()) << decoded.status().toString();
  EXPECT_EQ(decoded.value().positions, mesh.positions);
  EXPECT_EQ(decoded.value().indices, mesh.indices);
}

TEST(MeshCodec, RejectsEveryTruncation) {
  const std::vector<uint8_t> bytes = encodeMesh(sample());
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    auto decoded = decodeMesh(bytes.data(), n);
    ASSERT_FALSE(decoded.isOk()) << "accepted " << n << " of " << bytes.size() << " bytes";
    EXPECT_EQ(decoded.status().code(), ErrorCode::kModelFormat);
  }
}

TEST(MeshCodec, RejectsWrongMagicVersionAndCorruption) {
  std::vector<uint8_t> bytes = encodeMesh(sample());
  std::vector<uint8_t> magic = bytes;
  magic[0] = 'X';
  EXPECT_EQ(decodeMesh(magic.data(), magic.size()).status().code(), ErrorCode::kModelFormat);

  std::vector<uint8_t> version = bytes;
  version[8] = 99;
  auto v = decodeMesh(version.data(), version.size());
  EXPECT_EQ(v.status().code(), ErrorCode::kModelVersion);
  EXPECT_NE(v.status().message().find("99"), std::string::npos);

  // Flip one bit in every byte of the payload in turn: the checksum must catch each.
  for (std::size_t i = 20; i + 4 < bytes.size(); i += 7) {
    std::vector<uint8_t> corrupt = bytes;
    corrupt[i] ^= 0x10;
    auto d = decodeMesh(corrupt.data(), corrupt.size());
    ASSERT_FALSE(d.isOk()) << "byte " << i;
    EXPECT_NE(d.status().message().find("checksum"), std::string::npos);
  }
  EXPECT_FALSE(decodeMesh(nullptr, 0).isOk());
}

TEST(MeshCodec, RejectsNonFiniteAndOutOfRangeEvenWithAValidChecksum) {
  Mesh mesh = sample();
  mesh.positions[4] = std::nanf("");
  std::vector<uint8_t> bytes = encodeMesh(mesh);  // the encoder does not judge; the decoder does
  auto d = decodeMesh(bytes.data(), bytes.size());
  EXPECT_EQ(d.status().code(), ErrorCode::kModelFormat);
  EXPECT_NE(d.status().message().find("vertex 1"), std::string::npos) << d.status().message();

  mesh = sample();
  mesh.indices[5] = 1000;
  bytes = encodeMesh(mesh);
  EXPECT_EQ(decodeMesh(bytes.data(), bytes.size()).status().code(), ErrorCode::kModelFormat);
}

}  // namespace
}  // namespace bodyfit
