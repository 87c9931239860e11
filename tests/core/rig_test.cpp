// The rig (bodyfit/rig.h): its optional, versioned section of the model file (round trip, old
// files without it, typed errors), and the committed models' rig — skin weights symmetric, summing
// to one, every vertex weighted; mirrored body → mirrored joints; the joints of held-out
// population bodies and of stage-2 refined extreme bodies inside the body; estimate's joints.
#include "bodyfit/rig.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>

#include "bodyfit/estimate.h"
#include "bodyfit/mesh_codec.h"
#include "bodyfit/model.h"
#include "core/basis_fixture.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

using nlohmann::json;

const std::string kModels = std::string(BODYFIT_DATA_DIR) + "/models";

const ShapeModel& defaultModel(const std::string& sex) {
  static std::map<std::string, ShapeModel> cache;
  auto it = cache.find(sex);
  if (it == cache.end()) {
    auto bytes = io::readFile(kModels + "/" + sex + ".bfmodel");
    EXPECT_TRUE(bytes.isOk());
    auto model = ShapeModel::fromBytes(bytes.value().data(), bytes.value().size());
    EXPECT_TRUE(model.isOk()) << model.status().toString();
    if (!model.isOk()) std::abort();
    it = cache.emplace(sex, std::move(model).value()).first;
  }
  return it->second;
}

// Ray-casting parity along an irrational-ish direction: inside a closed mesh, odd crossings.
bool inside(const Mesh& mesh, const Eigen::Vector3d& p) {
  const Eigen::Vector3d dir = Eigen::Vector3d(0.1234, 0.9012, 0.4153).normalized();
  int crossings = 0;
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    const Eigen::Vector3d a = mesh.vertex(mesh.indices[3 * t]),
                          b = mesh.vertex(mesh.indices[3 * t + 1]),
                          c = mesh.vertex(mesh.indices[3 * t + 2]);
    const Eigen::Vector3d e1 = b - a, e2 = c - a, h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-12) continue;
    const Eigen::Vector3d s = p - a;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = dir.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(q) / det > 0) ++crossings;
  }
  return crossings % 2 == 1;
}

// The eye joints are the eyeballs' centres, in front of the closed body surface's eye sockets
// (the eyeballs are separate MakeHuman geometry that bodyfit drops): not expected inside.
std::vector<std::string> jointsOutside(const Rig& rig, const Mesh& body) {
  const std::vector<float> j = regressJoints(rig, body.positions);
  std::vector<std::string> out;
  for (std::size_t b = 0; b < rig.boneCount(); ++b)
    if (rig.boneNames[b] != "leftEye" && rig.boneNames[b] != "rightEye" &&
        !inside(body, Eigen::Vector3d(j[3 * b], j[3 * b + 1], j[3 * b + 2])))
      out.push_back(rig.boneNames[b]);
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// ------------------------------------------------------------------ file section

Rig tinyRig(std::size_t vertices) {
  Rig rig;
  rig.boneNames = {"hips", "spine"};
  rig.parents = {-1, 0};
  rig.taps = 2;
  rig.tapVertices = {0, 1, 2, 3};
  rig.tapWeights = {0.5f, 0.5f, 0.25f, 0.75f};
  for (std::size_t v = 0; v < vertices; ++v) {
    rig.skinJoints.insert(rig.skinJoints.end(), {0, 1, 0, 0});
    rig.skinWeights.insert(rig.skinWeights.end(), {200, 55, 0, 0});
  }
  return rig;
}

// The default model without its rig, and with a small one: both round-trip; corruptions of the
// section are typed errors naming it.
TEST(RigFile, OptionalVersionedSection) {
  // Stored as int16, so that the section's arrays are raw bytes this test can change in place.
  auto int16 = defaultModel("female").withBasisStorage(BasisStorage::kInt16);
  ASSERT_TRUE(int16.isOk()) << int16.status().toString();
  const ShapeModel& model = int16.value();
  auto plain = model.withRig(tinyRig(model.vertexCount()));
  ASSERT_TRUE(plain.isOk()) << plain.status().toString();
  const std::vector<uint8_t> bytes = plain.value().toBytes();
  auto back = ShapeModel::fromBytes(bytes.data(), bytes.size());
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  ASSERT_NE(back.value().rig(), nullptr);
  EXPECT_EQ(back.value().rig()->boneNames, plain.value().rig()->boneNames);
  EXPECT_EQ(back.value().rig()->tapWeights, plain.value().rig()->tapWeights);
  EXPECT_EQ(back.value().toBytes(), bytes);

  // Split header / data, change the header, and write a fresh checksum.
  uint32_t h = 0;
  std::memcpy(&h, bytes.data() + 12, 4);
  const json header = json::parse(bytes.begin() + 16, bytes.begin() + 16 + h);
  // Format version 2: the padded header is followed by its own checksum, then the data.
  const std::size_t start = (16 + h + 3) / 4 * 4 + 4;
  const std::vector<uint8_t> data(bytes.begin() + static_cast<long>(start), bytes.end() - 4);
  auto rebuild = [&](const json& hdr, const std::vector<uint8_t>& section) {
    const std::string text = hdr.dump();
    std::vector<uint8_t> out(bytes.begin(), bytes.begin() + 12);
    const uint32_t n = static_cast<uint32_t>(text.size());
    out.insert(out.end(), reinterpret_cast<const uint8_t*>(&n),
               reinterpret_cast<const uint8_t*>(&n) + 4);
    out.insert(out.end(), text.begin(), text.end());
    while (out.size() % 4) out.push_back(0);
    const uint32_t headerSum = fnv1a32(out.data(), out.size());
    out.insert(out.end(), reinterpret_cast<const uint8_t*>(&headerSum),
               reinterpret_cast<const uint8_t*>(&headerSum) + 4);
    out.insert(out.end(), section.begin(), section.end());
    const uint32_t sum = fnv1a32(out.data(), out.size());
    out.insert(out.end(), reinterpret_cast<const uint8_t*>(&sum),
               reinterpret_cast<const uint8_t*>(&sum) + 4);
    return out;
  };
  auto load = [](const std::vector<uint8_t>& b) {
    return ShapeModel::fromBytes(b.data(), b.size()).status();
  };
  EXPECT_TRUE(load(rebuild(header, data)).isOk());

  json newer = header;
  newer["rig"]["version"] = kRigVersion + 1;
  EXPECT_EQ(load(rebuild(newer, data)).code(), ErrorCode::kModelVersion);

  json noRig = header;
  noRig.erase("rig");
  const Status unknown = load(rebuild(noRig, data));
  EXPECT_EQ(unknown.code(), ErrorCode::kModelFormat);
  EXPECT_NE(unknown.message().find("unknown array 'rig_"), std::string::npos) << unknown.toString();

  json badParent = header;
  badParent["rig"]["parents"] = {-1, 5};
  const Status parent = load(rebuild(badParent, data));
  EXPECT_EQ(parent.code(), ErrorCode::kModelFormat);
  EXPECT_NE(parent.message().find("parent"), std::string::npos) << parent.toString();

  // Skin weights of vertex 0 summing to 254.
  // (with the array's own checksum made to match).
  std::vector<uint8_t> badSkin = data;
  json badSkinHeader = header;
  for (json& a : badSkinHeader["arrays"])
    if (a["name"] == "rig_skin_weights") {
      const std::size_t offset = a["offset"].get<std::size_t>();
      badSkin[offset] = 199;
      a["fnv1a32"] = fnv1a32(badSkin.data() + offset, a["bytes"].get<std::size_t>());
    }
  const Status skin = load(rebuild(badSkinHeader, badSkin));
  EXPECT_EQ(skin.code(), ErrorCode::kModelFormat);
  EXPECT_NE(skin.message().find("skin weights of vertex 0"), std::string::npos) << skin.toString();

  // A rig that does not fit the model is InvalidArgument from withRig.
  Rig wrong = tinyRig(model.vertexCount() - 1);
  EXPECT_EQ(model.withRig(wrong).status().code(), ErrorCode::kInvalidArgument);
}

// ------------------------------------------------------------------ the committed models' rigs

class DefaultRig : public ::testing::TestWithParam<std::string> {};

TEST_P(DefaultRig, SkeletonAndWeights) {
  const ShapeModel& model = defaultModel(GetParam());
  const Rig* rig = model.rig();
  ASSERT_NE(rig, nullptr) << "the model has no rig: run bodyfit rig-model (docs/rigging.md)";
  EXPECT_GE(rig->boneCount(), 53u);
  EXPECT_LE(rig->boneCount(), 55u);
  for (const char* required :
       {"hips", "spine", "head", "leftUpperLeg", "leftLowerLeg", "leftFoot", "rightUpperLeg",
        "rightLowerLeg", "rightFoot", "leftUpperArm", "leftLowerArm", "leftHand", "rightUpperArm",
        "rightLowerArm", "rightHand"})
    EXPECT_GE(rig->boneIndex(required), 0) << required;
  // Mirror of a bone by name.
  std::vector<int> mirrorBone(rig->boneCount());
  for (std::size_t b = 0; b < rig->boneCount(); ++b) {
    std::string n = rig->boneNames[b];
    if (n.rfind("left", 0) == 0)
      n = "right" + n.substr(4);
    else if (n.rfind("right", 0) == 0)
      n = "left" + n.substr(5);
    mirrorBone[b] = rig->boneIndex(n);
    ASSERT_GE(mirrorBone[b], 0) << rig->boneNames[b];
  }
  const auto& mirror = testing::bodyBasis().mirror();
  ASSERT_EQ(mirror.size(), model.vertexCount());
  // Symmetric exactly off the midline; on it (a vertex its own mirror image) a weight shared
  // equally by a left and a right bone cannot split an odd 255 evenly, so 1/255 apart there.
  std::size_t asymmetric = 0, midlineOff = 0;
  for (std::size_t v = 0; v < model.vertexCount(); ++v) {
    std::map<int, int> here, there;
    int sum = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      const int w = rig->skinWeights[4 * v + k];
      sum += w;
      if (w) here[mirrorBone[rig->skinJoints[4 * v + k]]] += w;
      const int wm = rig->skinWeights[4 * mirror[v] + k];
      if (wm) there[rig->skinJoints[4 * mirror[v] + k]] += wm;
    }
    ASSERT_EQ(sum, 255) << "vertex " << v;
    ASSERT_FALSE(here.empty()) << "vertex " << v << " unweighted";
    if (here == there) continue;
    if (mirror[v] != v) {
      ++asymmetric;
      continue;
    }
    for (const auto& [bone, w] : here)
      if (std::abs(w - (there.count(bone) ? there.at(bone) : 0)) > 1) ++midlineOff;
    for (const auto& [bone, w] : there)
      if (std::abs(w - (here.count(bone) ? here.at(bone) : 0)) > 1) ++midlineOff;
  }
  EXPECT_EQ(asymmetric, 0u) << "vertices whose weights differ from their mirror image's";
  EXPECT_EQ(midlineOff, 0u) << "midline vertices whose left and right weights differ by > 1/255";
}

TEST_P(DefaultRig, MirroredBodyGivesMirroredJoints) {
  const ShapeModel& model = defaultModel(GetParam());
  const Rig& rig = *model.rig();
  const auto& mirror = testing::bodyBasis().mirror();
  // An asymmetric body: the mean with a one-sided bulge, and its mirror image.
  Mesh body = model.meanMesh();
  for (std::size_t v = 0; v < body.vertexCount(); ++v)
    if (body.positions[3 * v] > 100) body.positions[3 * v + 1] += 0.05f * body.positions[3 * v];
  Mesh flipped = body;
  for (std::size_t v = 0; v < body.vertexCount(); ++v) {
    const Eigen::Vector3d p = body.vertex(mirror[v]);
    flipped.setVertex(v, Eigen::Vector3d(-p.x(), p.y(), p.z()));
  }
  const std::vector<float> a = regressJoints(rig, body.positions),
                           b = regressJoints(rig, flipped.positions);
  double worst = 0;
  for (std::size_t j = 0; j < rig.boneCount(); ++j) {
    std::string n = rig.boneNames[j];
    if (n.rfind("left", 0) == 0)
      n = "right" + n.substr(4);
    else if (n.rfind("right", 0) == 0)
      n = "left" + n.substr(5);
    const std::size_t m = static_cast<std::size_t>(rig.boneIndex(n));
    worst = std::max({worst, std::abs(double(a[3 * j]) + b[3 * m]),
                      std::abs(double(a[3 * j + 1]) - b[3 * m + 1]),
                      std::abs(double(a[3 * j + 2]) - b[3 * m + 2])});
  }
  EXPECT_LT(worst, 1e-3) << "mm";
}

// Held-out population bodies (the model's test split, rebuilt from the basis).
TEST_P(DefaultRig, HeldOutJointsInsideTheBody) {
  const ShapeModel& model = defaultModel(GetParam());
  auto text = io::readTextFile(kModels + "/" + GetParam() + "-population.json");
  ASSERT_TRUE(text.isOk());
  const json pop = json::parse(text.value());
  std::vector<std::string> names;
  for (const json& s : pop["sliders"]) names.push_back(s["name"]);
  std::size_t checked = 0, bad = 0;
  std::string where;
  for (std::size_t i = 0; i < model.testIndices().size(); i += 4) {  // every 4th: test time
    const json& body = pop["bodies"][model.testIndices()[i]];
    SliderValues v;
    for (auto it = pop["fixed"].begin(); it != pop["fixed"].end(); ++it)
      v[it.key()] = it->get<double>();
    for (std::size_t k = 0; k < names.size(); ++k) v[names[k]] = body["sliders"][k].get<double>();
    auto mesh = testing::bodyBasis().build(v);
    ASSERT_TRUE(mesh.isOk());
    const auto outside = jointsOutside(*model.rig(), mesh.value());
    ++checked;
    if (!outside.empty())
      ++bad, where += body["id"].get<std::string>() + ": " + joined(outside) + "; ";
  }
  EXPECT_EQ(bad, 0u) << where;
  EXPECT_GE(checked, 50u);
}

// Stage-2 refined bodies at the edges of the plausible ranges leave the PCA span.
TEST_P(DefaultRig, RefinedExtremeBodiesHaveJointsInside) {
  auto estimator = Estimator::create(defaultModel(GetParam()));
  ASSERT_TRUE(estimator.isOk());
  const std::vector<MeasurementValues> extremes = {
      {{"stature", 1500}, {"waist_circumference", 1150}, {"hip_circumference", 1300}},
      {{"stature", 1950}, {"waist_circumference", 640}, {"chest_circumference", 820}},
      {{"stature", 1700}, {"body_mass", 45}, {"hip_circumference", 820}},
      {{"stature", 1650}, {"body_mass", 130}, {"waist_circumference", 1250}},
  };
  for (const MeasurementValues& m : extremes) {
    auto e = estimator.value().estimate(m);
    ASSERT_TRUE(e.isOk()) << e.status().toString();
    ASSERT_EQ(e.value().joints.size(), 3 * defaultModel(GetParam()).rig()->boneCount());
    EXPECT_EQ(e.value().joints,
              regressJoints(*defaultModel(GetParam()).rig(), e.value().mesh.positions));
    const auto outside = jointsOutside(*defaultModel(GetParam()).rig(), e.value().mesh);
    EXPECT_TRUE(outside.empty()) << joined(outside);
  }
}

INSTANTIATE_TEST_SUITE_P(Sexes, DefaultRig, ::testing::Values("female", "male"));

}  // namespace
}  // namespace bodyfit
