#include "io/obj_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "bodyfit/halfedge.h"
#include "bodyfit/mesh.h"
#include "core/test_meshes.h"

namespace bodyfit {
namespace {

::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}

// A path of its own per test and process: several build trees may run this suite at once.
std::string tempPath(const std::string& name) {
  const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "bodyfit_obj_io_" + std::to_string(getpid()) + "_" + test->name() +
         "_" + name;
}

std::string writeText(const std::string& name, const std::string& text) {
  const std::string path = tempPath(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

bool sameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(ObjIoTest, RoundTripIsBitExact) {
  for (const auto& [name, mesh] : testing::allTestMeshes()) {
    SCOPED_TRACE(name);
    const std::string path = tempPath(name + ".obj");
    ASSERT_TRUE(io::writeObj(path, mesh).isOk());
    const Result<Mesh> read = io::readObj(path);
    ASSERT_TRUE(read.isOk()) << read.status().toString();
    EXPECT_TRUE(sameBits(read.value().positions, mesh.positions));
    EXPECT_EQ(read.value().indices, mesh.indices);
    std::remove(path.c_str());
  }
}

TEST(ObjIoTest, EveryKindOfFloatRoundTripsBitExactly) {
  // Random bit patterns cover every exponent, including subnormals; the named ones are the edges.
  std::vector<float> values = {0.0f,
                               -0.0f,
                               1.0f,
                               -1.0f,
                               0.1f,
                               1.0f / 3.0f,
                               16777217.0f,
                               std::numeric_limits<float>::max(),
                               std::numeric_limits<float>::lowest(),
                               std::numeric_limits<float>::min(),
                               std::numeric_limits<float>::denorm_min(),
                               -std::numeric_limits<float>::denorm_min(),
                               std::nextafter(1.0f, 2.0f),
                               std::nextafter(1.0f, 0.0f),
                               1234.5678f,
                               -987.654321f};
  std::mt19937 random(20240613);
  while (values.size() < 3000) {
    const uint32_t bits = random();
    float value;
    std::memcpy(&value, &bits, sizeof value);
    if (std::isfinite(value)) values.push_back(value);
  }
  while (values.size() % 3 != 0) values.push_back(0.5f);
  Mesh mesh;
  mesh.positions = values;
  const auto vertexCount = static_cast<uint32_t>(mesh.vertexCount());
  for (uint32_t v = 0; v + 2 < vertexCount; ++v)
    mesh.indices.insert(mesh.indices.end(), {v, v + 1, v + 2});

  const std::string path = tempPath("floats.obj");
  ASSERT_TRUE(io::writeObj(path, mesh, "every kind of float").isOk());
  const Result<Mesh> read = io::readObj(path);
  ASSERT_TRUE(read.isOk()) << read.status().toString();
  ASSERT_EQ(read.value().positions.size(), mesh.positions.size());
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    uint32_t want, got;
    std::memcpy(&want, &mesh.positions[i], sizeof want);
    std::memcpy(&got, &read.value().positions[i], sizeof got);
    ASSERT_EQ(got, want) << "coordinate " << i << " = " << mesh.positions[i];
  }
  EXPECT_EQ(read.value().indices, mesh.indices);
  std::remove(path.c_str());
}

TEST(ObjIoTest, ToObjStringWritesHeaderVerticesAndOneBasedFaces) {
  Mesh mesh;
  mesh.positions = {0, 0, 0, 1.5f, -2, 0.25f, 0, 1e-7f, 3e8f};
  mesh.indices = {0, 1, 2};
  EXPECT_EQ(io::toObjString(mesh, "made by bodyfit\nsecond line"),
            "# made by bodyfit\n"
            "# second line\n"
            "v 0 0 0\n"
            "v 1.5 -2 0.25\n"
            "v 0 1.00000001e-07 300000000\n"
            "f 1 2 3\n");
  EXPECT_EQ(io::toObjString(mesh, "").rfind("v 0 0 0\n", 0), 0u);  // no header line at all
}

TEST(ObjIoTest, HeaderCommentIsIgnoredOnRead) {
  const std::string path = tempPath("header.obj");
  const Mesh mesh = testing::box(2, 3, 4);
  ASSERT_TRUE(io::writeObj(path, mesh, "body 17\nv 9 9 9 (not a vertex)").isOk());
  const Result<Mesh> read = io::readObj(path);
  ASSERT_TRUE(read.isOk()) << read.status().toString();
  EXPECT_EQ(read.value().vertexCount(), 8u);
  std::remove(path.c_str());
}

TEST(ObjIoTest, QuadsAreTriangulated) {
  // A kite whose 2–4 diagonal is the shorter one: the split must use it.
  const std::string path = writeText("quad.obj",
                                     "v 0 0 0\nv 1 0 0\nv 2 2 0\nv 0 1 0\n"
                                     "f 1 2 3 4\n");
  const Result<Mesh> read = io::readObj(path);
  ASSERT_TRUE(read.isOk()) << read.status().toString();
  EXPECT_EQ(read.value().triangleCount(), 2u);
  EXPECT_EQ(read.value().indices, (std::vector<uint32_t>{0, 1, 3, 1, 2, 3}));
  const HalfedgeMesh he = HalfedgeMesh::build(read.value()).value();
  EXPECT_EQ(he.boundaryHalfedgeCount(), 4u);  // one consistently wound quad
  EXPECT_EQ(he.nonManifoldEdgeCount(), 0u);
  std::remove(path.c_str());
}

TEST(ObjIoTest, PolygonsAreFannedAndFaceAttributesIgnored) {
  const std::string path = writeText("pentagon.obj",
                                     "# texture and normal indices are accepted and dropped\n"
                                     "v 0 0 0\nv 2 0 0\nv 3 1 0\nv 1 2 0\nv -1 1 0\n"
                                     "vt 0 0\nvn 0 0 1\n"
                                     "f 1/1/1 2/1/1 3/1/1 4/1/1 5/1/1\n"
                                     "f -5//1 -4//1 -3//1\n");
  const Result<Mesh> read = io::readObj(path);
  ASSERT_TRUE(read.isOk()) << read.status().toString();
  EXPECT_EQ(read.value().indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 1, 2}));
  std::remove(path.c_str());
}

TEST(ObjIoTest, CubeFixtureReadsToTwelveTrianglesOfVolumeOne) {
  const std::string path = std::string(BODYFIT_FIXTURES_DIR) + "/cube_quads.obj";
  const Result<Mesh> read = io::readObj(path);
  ASSERT_TRUE(read.isOk()) << read.status().toString();
  const Mesh& cube = read.value();
  EXPECT_EQ(cube.vertexCount(), 8u);
  EXPECT_EQ(cube.triangleCount(), 12u);
  EXPECT_EQ(signedVolume(cube), 1.0);
  const BoundingBox bounds = boundingBox(cube);
  EXPECT_EQ(bounds.min, Eigen::Vector3d::Zero());
  EXPECT_EQ(bounds.max, Eigen::Vector3d::Ones());
  const HalfedgeMesh he = HalfedgeMesh::build(cube).value();
  EXPECT_TRUE(he.validate().isOk()) << he.validate().toString();
  EXPECT_EQ(he.eulerCharacteristic(), 2);
}

TEST(ObjIoTest, MissingFileIsAnIoErrorNamingThePath) {
  const std::string path = tempPath("does_not_exist.obj");
  const Result<Mesh> read = io::readObj(path);
  EXPECT_EQ(read.status().code(), ErrorCode::kIo);
  EXPECT_TRUE(contains(read.status().message(), path));
}

TEST(ObjIoTest, DirectoryIsAnIoError) {
  const Result<Mesh> read = io::readObj(::testing::TempDir());
  EXPECT_EQ(read.status().code(), ErrorCode::kIo);
  EXPECT_TRUE(contains(read.status().message(), ::testing::TempDir()));
}

TEST(ObjIoTest, GarbageIsAFormatErrorNamingThePath) {
  std::string garbage = "this is not an obj file\n";
  std::mt19937 random(7);
  for (int i = 0; i < 4096; ++i) garbage.push_back(static_cast<char>(random() % 256));
  const std::string path = writeText("garbage.obj", garbage);
  const Result<Mesh> read = io::readObj(path);
  EXPECT_EQ(read.status().code(), ErrorCode::kModelFormat) << read.status().toString();
  EXPECT_TRUE(contains(read.status().message(), path));
  std::remove(path.c_str());
}

TEST(ObjIoTest, FileWithoutFacesIsAFormatError) {
  for (const std::string& text : {std::string(""), std::string("v 0 0 0\nv 1 0 0\nv 0 1 0\n")}) {
    const std::string path = writeText("no_faces.obj", text);
    const Result<Mesh> read = io::readObj(path);
    EXPECT_EQ(read.status().code(), ErrorCode::kModelFormat);
    EXPECT_EQ(read.status().message(), path + ": has no faces");
    std::remove(path.c_str());
  }
}

TEST(ObjIoTest, MissingVertexIsAFormatError) {
  // A bad index must be an error whatever the polygon size, never a silently dropped face.
  for (const std::string& face : {std::string("f 1 2 4"), std::string("f 1 2 3 4"),
                                  std::string("f 1 2 3 2 4"), std::string("f -4 1 2")}) {
    SCOPED_TRACE(face);
    const std::string path =
        writeText("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + face + "\n");
    const Result<Mesh> read = io::readObj(path);
    EXPECT_EQ(read.status().code(), ErrorCode::kModelFormat) << read.status().toString();
    EXPECT_TRUE(contains(read.status().message(), path + ": face 0 refers to vertex "));
    EXPECT_TRUE(contains(read.status().message(), "but the file has 3 vertices"));
    std::remove(path.c_str());
  }
}

TEST(ObjIoTest, ZeroIndexIsAFormatError) {
  const std::string path = writeText("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  const Result<Mesh> read = io::readObj(path);
  EXPECT_EQ(read.status().code(), ErrorCode::kModelFormat);
  EXPECT_TRUE(contains(read.status().message(), path));
  std::remove(path.c_str());
}

TEST(ObjIoTest, WritingToAMissingDirectoryIsAnIoErrorNamingThePath) {
  const std::string path = tempPath("no_such_dir") + "/mesh.obj";
  const Status status = io::writeObj(path, testing::unitTetrahedron());
  EXPECT_EQ(status.code(), ErrorCode::kIo);
  EXPECT_TRUE(contains(status.message(), path));
}

TEST(ObjIoTest, WritingAnInvalidMeshIsRefused) {
  Mesh mesh = testing::unitTetrahedron();
  mesh.positions[0] = std::numeric_limits<float>::quiet_NaN();
  const std::string path = tempPath("nan.obj");
  const Status status = io::writeObj(path, mesh);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(status.message(), "vertex 0"));
  EXPECT_EQ(io::readObj(path).status().code(), ErrorCode::kIo);  // nothing was written
}

}  // namespace
}  // namespace bodyfit
