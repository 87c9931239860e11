// The body basis: the MakeHuman body template plus the body-shape morph targets (restricted to the
// 13,380 body vertices), and the rules that mix them from named slider values.
//
// body = template + Σ_t weight_t · offset_t, weight_t = Π of the factors the target names. A factor
// is a macro token ("female", "young", "maxweight", "african" ...) computed from the macro sliders
// by MakeHuman's documented mixing rules (docs/makehuman.md §4), or one side of a simple
// modifier ("measure-waist:incr" = max(0, v), ":decr" = max(0, −v)). Left and right limb targets
// name the same slider, so bodies stay mirror-symmetric. Loads from bytes: the core does no I/O.
//
// File layout, little-endian: char[8] "BFBASIS\0", uint32 version, uint32 header length H, H bytes
// of JSON (counts, units, sliders, factors, targets with their factor ids and sizes), then the
// arrays in header order, each 4-byte aligned: template positions float32[3V] (mm), indices
// uint32[3T], mirror map uint32[V], and per target uint32 vertex ids[n] + int16 offsets[3n] (units
// of offsetScaleMm), then a uint32 FNV-1a checksum of every byte before it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit {

inline constexpr uint32_t kBodyBasisVersion = 1;

struct SliderInfo {
  std::string name;   // e.g. "gender", "measure-waist", "upperleg-scale-depth"
  std::string group;  // "macro", "ethnicity", "measure", "torso", "armslegs", ...
  double min = 0;
  double max = 1;
  double defaultValue = 0;
};

// Slider name → value. Sliders not named keep their default.
using SliderValues = std::map<std::string, double>;

struct MorphTarget {
  std::string name;                 // source name, e.g. "measure/measure-waist-increase"
  std::vector<uint32_t> factorIds;  // indices into BodyBasis::factors(); weight = product
  std::vector<uint32_t> vertices;   // vertex ids with a non-zero offset, ascending
  std::vector<int16_t> offsets;     // 3 per vertex, times offsetScaleMm
};

class BodyBasis {
 public:
  // What an importer provides; fromParts checks it is consistent.
  struct Parts {
    Mesh templateMesh;             // millimetres, as in the source (not re-centred)
    std::vector<uint32_t> mirror;  // vertex i ↔ mirror[i] under x → −x
    std::vector<SliderInfo> sliders;
    std::vector<std::string> factors;
    std::vector<MorphTarget> targets;
    double offsetScaleMm = 0.1;
    std::string provenance;  // free text: source package, licence
  };
  static Result<BodyBasis> fromParts(Parts parts);

  // Parses bytes from toBytes(). ModelFormat (bad magic, truncated, sizes that disagree, bad
  // checksum, ids out of range) or ModelVersion, with what was wrong.
  static Result<BodyBasis> fromBytes(const uint8_t* data, std::size_t size);
  std::vector<uint8_t> toBytes() const;

  const Mesh& templateMesh() const { return parts_.templateMesh; }
  const std::vector<uint32_t>& mirror() const { return parts_.mirror; }
  const std::vector<SliderInfo>& sliders() const { return parts_.sliders; }
  const std::vector<std::string>& factors() const { return parts_.factors; }
  const std::vector<MorphTarget>& targets() const { return parts_.targets; }
  double offsetScaleMm() const { return parts_.offsetScaleMm; }
  const std::string& provenance() const { return parts_.provenance; }

  // InvalidArgument for an unknown name (the message lists the valid names), a value outside its
  // slider's range or not finite (the message names the slider and its range), or ethnicities that
  // are all zero.
  Status checkSliders(const SliderValues& values) const;

  // Every target's weight for these slider values (after checkSliders).
  Result<std::vector<double>> targetWeights(const SliderValues& values) const;

  // The body for these slider values: feet on the floor (min y = 0), centred in x and z.
  Result<Mesh> build(const SliderValues& values) const;

  // The template itself (no targets applied), aligned like build()'s bodies.
  Mesh alignedTemplate() const;

 private:
  explicit BodyBasis(Parts parts) : parts_(std::move(parts)) {}
  Parts parts_;
};

// Translates a body so that its lowest vertex is at y = 0 and its bounding box is centred on
// x = 0 and z = 0 (the alignment every bodyfit body has).
void alignToFloor(Mesh& mesh);

// Values of named factors for complete slider values (every slider present): macro tokens by
// MakeHuman's rules, "<slider>:incr" / "<slider>:decr" for simple modifiers. Unknown factor names
// are InvalidArgument (an importer bug or a corrupt file).
Result<std::vector<double>> evaluateFactors(const std::vector<std::string>& factors,
                                            const std::map<std::string, double>& sliders);

}  // namespace bodyfit
