#include "rig/humanoid.h"

#include <map>

namespace bodyfit::rig {
namespace {

std::vector<HumanoidBone> makeBones() {
  std::vector<HumanoidBone> bones = {
      {"hips", "", "spine05", "hips"},
      {"spine", "hips", "spine04", "spine"},
      {"chest", "spine", "spine02", "chest"},
      {"upperChest", "chest", "spine01", "upperChest"},
      {"neck", "upperChest", "neck01", "neck"},
      {"head", "neck", "head", "head"},
      {"jaw", "head", "jaw", "jaw"},
  };
  // Both sides from one table; "L" is replaced by the side's MakeHuman suffix.
  struct Sided {
    const char* name;
    const char* parent;  // a sided name (without side) or a midline bone
    const char* makehuman;
    bool parentSided;
  };
  const Sided sided[] = {
      {"Eye", "head", "eye", false},
      {"UpperLeg", "hips", "upperleg01", false},
      {"LowerLeg", "UpperLeg", "lowerleg01", true},
      {"Foot", "LowerLeg", "foot", true},
      {"Toes", "Foot", "toe3-1", true},
      {"Shoulder", "upperChest", "clavicle", false},
      {"UpperArm", "Shoulder", "upperarm01", true},
      {"LowerArm", "UpperArm", "lowerarm01", true},
      {"Hand", "LowerArm", "wrist", true},
      {"ThumbMetacarpal", "Hand", "finger1-1", true},
      {"ThumbProximal", "ThumbMetacarpal", "finger1-2", true},
      {"ThumbDistal", "ThumbProximal", "finger1-3", true},
      {"IndexProximal", "Hand", "finger2-1", true},
      {"IndexIntermediate", "IndexProximal", "finger2-2", true},
      {"IndexDistal", "IndexIntermediate", "finger2-3", true},
      {"MiddleProximal", "Hand", "finger3-1", true},
      {"MiddleIntermediate", "MiddleProximal", "finger3-2", true},
      {"MiddleDistal", "MiddleIntermediate", "finger3-3", true},
      {"RingProximal", "Hand", "finger4-1", true},
      {"RingIntermediate", "RingProximal", "finger4-2", true},
      {"RingDistal", "RingIntermediate", "finger4-3", true},
      {"LittleProximal", "Hand", "finger5-1", true},
      {"LittleIntermediate", "LittleProximal", "finger5-2", true},
      {"LittleDistal", "LittleIntermediate", "finger5-3", true},
  };
  // The strings must outlive the table: keep them in a static store.
  static std::vector<std::string> store;
  store.reserve(4 * 2 * std::size(sided));
  auto keep = [](std::string s) { return store.emplace_back(std::move(s)).c_str(); };
  for (const char* side : {"left", "right"}) {
    const std::string mh = side[0] == 'l' ? ".L" : ".R";
    const char* other = side[0] == 'l' ? "right" : "left";
    for (const Sided& s : sided)
      bones.push_back({keep(side + std::string(s.name)),
                       s.parentSided ? keep(side + std::string(s.parent)) : s.parent,
                       keep(s.makehuman + mh), keep(other + std::string(s.name))});
  }
  return bones;
}

// Twist bones, and the bones between two humanoid joints, go to the humanoid bone above them.
const std::map<std::string, std::string>& explicitFolds() {
  static const std::map<std::string, std::string> folds = [] {
    std::map<std::string, std::string> f = {
        {"root", "hips"},     {"spine05", "hips"},       {"spine04", "spine"}, {"spine03", "spine"},
        {"spine02", "chest"}, {"spine01", "upperChest"}, {"neck01", "neck"},   {"neck02", "neck"},
        {"neck03", "neck"},   {"head", "head"},          {"jaw", "jaw"}};
    for (const char* side : {"left", "right"}) {
      const std::string s = side, mh = side[0] == 'l' ? ".L" : ".R";
      f["pelvis" + mh] = "hips";
      f["breast" + mh] = "upperChest";
      f["eye" + mh] = s + "Eye";
      f["upperleg01" + mh] = f["upperleg02" + mh] = s + "UpperLeg";
      f["lowerleg01" + mh] = f["lowerleg02" + mh] = s + "LowerLeg";
      f["foot" + mh] = s + "Foot";
      f["clavicle" + mh] = f["shoulder01" + mh] = s + "Shoulder";
      f["upperarm01" + mh] = f["upperarm02" + mh] = s + "UpperArm";
      f["lowerarm01" + mh] = f["lowerarm02" + mh] = s + "LowerArm";
      f["wrist" + mh] = s + "Hand";
      for (int m = 1; m <= 4; ++m) f["metacarpal" + std::to_string(m) + mh] = s + "Hand";
      for (int t = 1; t <= 5; ++t)
        for (int k = 1; k <= 3; ++k)
          f["toe" + std::to_string(t) + "-" + std::to_string(k) + mh] = s + "Toes";
      const char* fingers[] = {"Thumb", "Index", "Middle", "Ring", "Little"};
      const char* thumbParts[] = {"Metacarpal", "Proximal", "Distal"};
      const char* fingerParts[] = {"Proximal", "Intermediate", "Distal"};
      for (int d = 1; d <= 5; ++d)
        for (int k = 1; k <= 3; ++k)
          f["finger" + std::to_string(d) + "-" + std::to_string(k) + mh] =
              s + fingers[d - 1] + (d == 1 ? thumbParts[k - 1] : fingerParts[k - 1]);
    }
    return f;
  }();
  return folds;
}

}  // namespace

const std::vector<HumanoidBone>& humanoidBones() {
  static const std::vector<HumanoidBone> bones = makeBones();
  return bones;
}

std::string foldedInto(const std::string& makehumanBone,
                       const std::vector<std::pair<std::string, std::string>>& makehumanParents) {
  std::map<std::string, std::string> parentOf(makehumanParents.begin(), makehumanParents.end());
  std::string bone = makehumanBone;
  for (std::size_t guard = 0; guard <= makehumanParents.size(); ++guard) {
    auto fold = explicitFolds().find(bone);
    if (fold != explicitFolds().end()) return fold->second;
    auto up = parentOf.find(bone);
    if (up == parentOf.end() || up->second.empty()) return "";
    bone = up->second;
  }
  return "";
}

}  // namespace bodyfit::rig
