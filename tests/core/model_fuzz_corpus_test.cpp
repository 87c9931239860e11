// The shape-model loader's fuzz corpus (tests/fuzz, made by tests/fuzz/run_fuzz.sh) as a
// regression test: every input the fuzzer kept must load to a typed error or a valid model, never
// crash (the ASan build of this suite, BODYFIT_SANITIZE, also catches bad reads).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "bodyfit/mesh_codec.h"
#include "bodyfit/model.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

namespace fs = std::filesystem;

const fs::path kFuzzDir = fs::path(BODYFIT_FIXTURES_DIR) / ".." / "fuzz";

std::vector<fs::path> filesIn(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// The fuzz build does not check the checksum (so mutations reach the parser); rewriting it makes
// this build see the same bytes as the fuzzer did.
std::vector<uint8_t> withChecksum(std::vector<uint8_t> bytes) {
  if (bytes.size() < 4) return bytes;
  const uint32_t sum = fnv1a32(bytes.data(), bytes.size() - 4);
  std::memcpy(bytes.data() + bytes.size() - 4, &sum, 4);
  return bytes;
}

// A typed error, or a model that survives its own round trip and evaluates without NaN.
void expectTypedErrorOrValidModel(const std::vector<uint8_t>& bytes, const std::string& what,
                                  int& valid) {
  auto model = ShapeModel::fromBytes(bytes.data(), bytes.size());
  if (!model.isOk()) {
    const ErrorCode code = model.status().code();
    EXPECT_TRUE(code == ErrorCode::kModelFormat || code == ErrorCode::kModelVersion)
        << what << ": " << model.status().toString();
    EXPECT_FALSE(model.status().message().empty()) << what;
    return;
  }
  ++valid;
  const ShapeModel& m = model.value();
  const std::vector<uint8_t> again = m.toBytes();
  auto reloaded = ShapeModel::fromBytes(again.data(), again.size());
  ASSERT_TRUE(reloaded.isOk()) << what << ": " << reloaded.status().toString();
  EXPECT_EQ(reloaded.value().toBytes(), again) << what;
  const Mesh mean = m.reconstruct(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(m.components())));
  EXPECT_TRUE(validateMeshData(mean).isOk()) << what;
}

TEST(ModelFuzzCorpus, SeedsAreValidModels) {
  const std::vector<fs::path> seeds = filesIn(kFuzzDir / "seeds");
  ASSERT_FALSE(seeds.empty()) << "no seeds in " << (kFuzzDir / "seeds");
  for (const fs::path& path : seeds) {
    auto bytes = io::readFile(path.string());
    ASSERT_TRUE(bytes.isOk());
    auto model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
    // A seed that no longer loads means the format changed: regenerate them (run_fuzz.sh seeds).
    ASSERT_TRUE(model.isOk()) << path << ": " << model.status().toString();
    EXPECT_EQ(model.value().toBytes(), bytes.value()) << path;
  }
}

TEST(ModelFuzzCorpus, EveryCorpusInputIsATypedErrorOrAValidModel) {
  const std::vector<fs::path> corpus = filesIn(kFuzzDir / "corpus");
  ASSERT_GE(corpus.size(), 10u) << "the fuzz corpus " << (kFuzzDir / "corpus") << " is missing";
  int valid = 0;
  for (const fs::path& path : corpus) {
    auto bytes = io::readFile(path.string());
    ASSERT_TRUE(bytes.isOk());
    expectTypedErrorOrValidModel(bytes.value(), path.filename().string(), valid);
    expectTypedErrorOrValidModel(withChecksum(bytes.value()),
                                 path.filename().string() + " (checksum rewritten)", valid);
  }
  std::printf("%zu corpus inputs, %d loads valid (as-is or with the checksum rewritten)\n",
              corpus.size(), valid);
}

}  // namespace
}  // namespace bodyfit
