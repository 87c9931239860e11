// The measurement engine: the 24 tape measurements of docs/measurements.md §1 on any body
// with the template's topology, with analytic gradients and the geometry used ("explain").
//
// Definitions are data (a MeasurementSet, JSON): landmarks are weighted sums of template vertices,
// found once on the template and shipped with it (data/measurements.json, later inside every
// model file), so every body and every tool measures the same way. Kinds (docs/method.md §3):
//   height     landmark y above the floor (the lowest vertex of the body)
//   euclidean  straight distance between two landmarks
//   geodesic   length of a fixed surface path (vertices and edge points) found once on the
//              template
//   girth      convex-hull perimeter of the plane cut loop around a reference landmark
//   volume     mesh volume × density (body mass, kg)
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bodyfit/halfedge.h"
#include "bodyfit/mesh.h"
#include "bodyfit/shortest_path.h"
#include "bodyfit/status.h"

namespace bodyfit {

enum class MeasurementKind { kHeight, kEuclidean, kGeodesic, kGirth, kVolume };

// "height", "euclidean", "geodesic", "girth", "volume".
const char* measurementKindName(MeasurementKind kind);

// A point on every body: Σ weights[k] · p[vertices[k]] (weights sum to 1).
struct Landmark {
  std::string name;
  std::vector<uint32_t> vertices;
  std::vector<double> weights;
  std::string how;  // how it was found on the template, for people
};

// The landmark's point on `body` (the weighted sum above). Precondition: its vertex ids are in
// range (MeasurementSet / Measurer::create check them).
Eigen::Vector3d landmarkPoint(const Landmark& landmark, const Mesh& body);

// How a girth's plane is placed on a body. The plane passes through `origin` moved `offsetMm`
// along the normal; the normal is
//   vertical: +y, tilted forward (towards +z) by tiltDegrees: the plane then rises towards the
//             back, as a plane normal to the forward-leaning neck does;
//   axis:     from landmark axisFrom towards axisTo (limb girths: normal to the limb axis);
//   through:  the plane contains the x axis direction and the line origin → `through` (e.g. the
//             head girth through the brow and the back of the head).
struct GirthPlane {
  enum class Normal { kVertical, kAxis, kThrough };
  Normal normal = Normal::kVertical;
  std::string origin;
  std::string axisFrom, axisTo, through;
  double tiltDegrees = 0;
  double offsetMm = 0;
};

// The values an estimate accepts for a measurement (mm, kg for body_mass), inclusive.
struct PlausibleRange {
  double min = 0, max = 0;
};

struct MeasurementDefinition {
  std::string name;  // stable API name, e.g. "waist_circumference"
  MeasurementKind kind = MeasurementKind::kHeight;
  std::string description;
  double allowanceMm = 0;  // ISO 20685-1 allowance (kg for body_mass)
  // height: landmark a; euclidean: a → b.
  std::string a, b;
  // geodesic: the surface path, and the landmarks it was found through (for people).
  std::vector<PathPoint> path;
  std::vector<std::string> via;
  // girth
  GirthPlane plane;
  std::string reference;  // the loop nearest this landmark (0 when it lies inside the loop)
  bool allLoops = false;  // hull over every loop the plane cuts (shoulder girth: both arms)
  // Which cut points of the chosen loop the tape goes around. Applied after choosing the loop,
  // so a loop where limbs have fused with the torso or with each other is not split first
  // (docs/population.md §3): kTorso drops points on arm edges (chest girth under the arms), kArm
  // keeps only them (upper arm pressed to the chest), kLeft keeps x >= 0 (one thigh of thighs that
  // touch: the tape closes along the midline).
  enum class Keep { kAll, kTorso, kArm, kLeft };
  Keep keep = Keep::kAll;
  // volume
  double densityKgPerM3 = 1000;
  // The plausible range the definitions state (JSON "plausible_range": [min, max]); without one
  // a model takes its population's (ShapeModel::plausibleRange).
  std::optional<PlausibleRange> plausibleRange;
};

struct MeasurementSet {
  uint32_t vertexCount = 0;  // of the template these definitions belong to
  std::vector<Landmark> landmarks;
  std::vector<MeasurementDefinition> measurements;
  std::vector<uint32_t> armVertices;  // sorted; vertices whose dominant skin bone is an arm bone
  std::string provenance;

  // Index of the landmark / measurement called `name`, or −1; the landmark, or nullptr.
  int landmarkIndex(const std::string& name) const;
  const Landmark* findLandmark(const std::string& name) const;
  int measurementIndex(const std::string& name) const;

  // Parses and checks the JSON form (data/measurements.json). ModelFormat naming what is wrong:
  // unknown kinds, landmark names that do not exist, vertex ids out of range, weights that do not
  // sum to 1, empty paths, duplicate measurement names, a plausible range that is not finite
  // with min < max.
  static Result<MeasurementSet> fromJson(const std::string& text);
  std::string toJson() const;
};

// The vertices where a body's self-contact is not body shape, so intersection checks leave them
// out: MakeHuman's own creases fold and touch there on the default body already (toes: 40
// triangle pairs; nostrils and eyes: 10; ears and eyelids flip under the default macros). Head =
// above neck_front, feet = below ankle_narrow_l, hands = arm vertices below stylion_l, on the
// template. InvalidArgument when the set lacks those landmarks or an arm vertex is out of range.
Result<std::vector<bool>> contactExemptVertices(const Mesh& templateMesh,
                                                const MeasurementSet& set);

// ∂value/∂p_v for the few vertices a measurement depends on (duplicates summed).
struct SparseGradient {
  std::vector<uint32_t> vertices;
  std::vector<Eigen::Vector3d> d;
};

struct MeasurementExplain {
  // Girths: the hull points in order (closed loop); geodesics: the path polyline; heights: the
  // landmark and its foot on the floor; euclidean: the two landmarks; volume: empty.
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d planeOrigin = Eigen::Vector3d::Zero();  // girths only
  Eigen::Vector3d planeNormal = Eigen::Vector3d::Zero();
};

struct MeasurementResult {
  double value = 0;            // mm, kg for volume
  SparseGradient gradient;     // filled when asked for
  MeasurementExplain explain;  // filled when asked for
};

class Measurer {
 public:
  // Checks `set` against the template (ids in range, landmarks exist, vertex count matches) and
  // builds the connectivity every cut reuses.
  static Result<Measurer> create(const Mesh& templateMesh, MeasurementSet set);

  const MeasurementSet& definitions() const;
  std::size_t size() const;
  // Index of a measurement by name, or −1.
  int indexOf(const std::string& name) const;

  // Every measurement's value, in definition order. InvalidArgument when the body has another
  // vertex or triangle count than the template (naming both) or a non-finite coordinate (naming
  // the vertex); NoIntersection naming the measurement when a girth plane misses the body.
  Result<std::vector<double>> measure(const Mesh& body) const;

  // Values plus, on request, gradients (girths: cut parameters t and hull membership held fixed,
  // docs/method.md §3) and explain geometry.
  Result<std::vector<MeasurementResult>> measureDetailed(const Mesh& body, bool gradients,
                                                         bool explain) const;

  // Girths evaluated with a frozen cut: the same edges, t values and hull order as on `frozenOn`,
  // moved with the vertices of `body`. This is the function whose exact gradient
  // measureDetailed reports for girths (the finite-difference tests use it).
  Result<double> frozenGirth(const Mesh& frozenOn, const Mesh& body, int index) const;

  // Definitions resolved to indices, and the template's connectivity (opaque: measure.cpp).
  struct Impl;

 private:
  explicit Measurer(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  Status checkBody(const Mesh& body) const;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace bodyfit
