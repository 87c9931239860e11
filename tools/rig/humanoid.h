// The humanoid skeleton bodyfit exports: VRM 1.0's humanoid bones (55: every required and
// optional one but none missing from MakeHuman's default skeleton), each placed at the head joint
// of one MakeHuman bone and taking the skin weights of the MakeHuman bones folded into it.
#pragma once

#include <string>
#include <vector>

namespace bodyfit::rig {

struct HumanoidBone {
  const char* name;        // VRM humanoid bone name (no dots: glTF loaders strip them)
  const char* parent;      // "" for the root (hips)
  const char* makehuman;   // MakeHuman bone whose head joint is this bone's joint
  const char* mirrorName;  // the other side's bone, or this bone's name on the midline
};

// Parents before children. Left is the body's left (+x), as in VRM.
const std::vector<HumanoidBone>& humanoidBones();

// The humanoid bone a MakeHuman bone's weights go to: an explicit table for the spine, twist
// bones (upperarm02 → upperArm ...), clavicle + shoulder01, metacarpals, toes; any other bone
// (face, tongue, eyelids) folds into its nearest mapped ancestor. "" for an unknown bone name.
std::string foldedInto(const std::string& makehumanBone,
                       const std::vector<std::pair<std::string, std::string>>& makehumanParents);

}  // namespace bodyfit::rig
