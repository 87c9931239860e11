#include "landmarks/find_landmarks.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bodyfit/halfedge.h"
#include "bodyfit/shortest_path.h"
#include "io/file_io.h"
#include "landmarks/sleeve_path.h"
#include "makehuman/makehuman_import.h"

namespace bodyfit::landmarks {
namespace {

using Eigen::Vector3d;
using nlohmann::json;

// What the rules search: the aligned template, its symmetry, the skeleton's joints and the arms.
struct Body {
  Mesh mesh;
  std::vector<uint32_t> mirror;
  std::map<std::string, Vector3d> joints;  // MakeHuman joint name → position (mm, aligned)
  std::map<std::string, std::vector<uint32_t>> jointVertices;  // the source's vertex lists
  std::vector<bool> arm;
  double stature = 0;

  std::vector<Vector3d> normal;  // area-weighted vertex normals
  Vector3d p(uint32_t v) const { return mesh.vertex(v); }
  bool midline(uint32_t v) const { return mirror[v] == v; }
  // Front and back of the midline by the surface normal: the bounding box is centred on the toes,
  // so z alone does not tell (the front of the neck lies at z < 0).
  bool frontMidline(uint32_t v) const { return midline(v) && normal[v].z() > 0; }
  bool backMidline(uint32_t v) const { return midline(v) && normal[v].z() < 0; }
  uint32_t count() const { return static_cast<uint32_t>(mesh.vertexCount()); }
};

Status ruleFailed(const std::string& landmark) {
  return Status(ErrorCode::kModelFormat, "landmark rule for '" + landmark + "' found no vertex");
}

// The vertex maximising `score` among those passing `keep`.
Result<uint32_t> best(const Body& b, const std::string& name,
                      const std::function<bool(uint32_t)>& keep,
                      const std::function<double(uint32_t)>& score) {
  uint32_t found = b.count();
  double top = -std::numeric_limits<double>::infinity();
  for (uint32_t v = 0; v < b.count(); ++v)
    if (keep(v) && score(v) > top) top = score(v), found = v;
  if (found == b.count()) return ruleFailed(name);
  return found;
}

Result<Body> loadBody(const BodyBasis& basis, const std::string& packageDir) {
  Body b;
  BODYFIT_ASSIGN_OR_RETURN(b.mesh, basis.build({}));
  b.mirror = basis.mirror();
  b.stature = boundingBox(b.mesh).size().y();
  b.normal.assign(b.mesh.vertexCount(), Vector3d::Zero());
  for (std::size_t f = 0; f < b.mesh.triangleCount(); ++f) {
    const uint32_t* t = &b.mesh.indices[3 * f];
    const Vector3d n = (b.mesh.vertex(t[1]) - b.mesh.vertex(t[0]))
                           .cross(b.mesh.vertex(t[2]) - b.mesh.vertex(t[0]));
    for (int k = 0; k < 3; ++k) b.normal[t[k]] += n;
  }
  const Mesh& base = basis.templateMesh();

  const std::string path =
      (std::filesystem::path(packageDir) / "public/data/models/human_full_size.json").string();
  BODYFIT_ASSIGN_OR_RETURN(std::string text, io::readTextFile(path));
  json model = json::parse(text, nullptr, false);
  if (model.is_discarded() || !model.is_object())
    return Status(ErrorCode::kModelFormat, path + ": not JSON");
  json& vertices = model["vertices"];
  json& jointLists = model["metadata"]["joint_pos_idxs"];
  json& bones = model["bones"];
  json& skinIndices = model["skinIndices"];
  json& skinWeights = model["skinWeights"];
  if (!vertices.is_array() || !jointLists.is_object() || !bones.is_array() ||
      skinIndices.size() != 4 * makehuman::kSourceVertexCount ||
      skinWeights.size() != 4 * makehuman::kSourceVertexCount)
    return Status(ErrorCode::kModelFormat, path + ": lacks skeleton or skin weights");
  for (auto it = jointLists.begin(); it != jointLists.end(); ++it) {
    Vector3d sum = Vector3d::Zero();
    for (const json& id : it.value()) {
      const std::size_t v = id.get<std::size_t>();
      b.jointVertices[it.key()].push_back(static_cast<uint32_t>(v));
      sum += 100.0 * Vector3d(vertices[3 * v].get<double>(), vertices[3 * v + 1].get<double>(),
                              vertices[3 * v + 2].get<double>());
    }
    // The skeleton sits on the base mesh; carry each joint to the default body with the mean
    // displacement of its 8 nearest body vertices.
    const Vector3d onBase = sum / static_cast<double>(it.value().size());
    std::vector<std::pair<double, uint32_t>> near;
    for (uint32_t v = 0; v < base.vertexCount(); ++v)
      near.emplace_back((base.vertex(v) - onBase).squaredNorm(), v);
    std::partial_sort(near.begin(), near.begin() + 8, near.end());
    Vector3d move = Vector3d::Zero();
    for (int k = 0; k < 8; ++k) move += b.mesh.vertex(near[k].second) - base.vertex(near[k].second);
    b.joints[it.key()] = onBase + move / 8;
  }
  b.arm.assign(b.count(), false);
  for (uint32_t v = 0; v < b.count(); ++v) {
    int dominant = 0;
    for (int k = 1; k < 4; ++k)
      if (skinWeights[4 * v + k].get<double>() > skinWeights[4 * v + dominant].get<double>())
        dominant = k;
    const std::string bone = bones[skinIndices[4 * v + dominant].get<std::size_t>()]["name"];
    for (const char* prefix : {"upperarm", "lowerarm", "wrist", "finger", "metacarpal"})
      if (bone.rfind(prefix, 0) == 0) b.arm[v] = true;
  }
  return b;
}

Vector3d joint(const Body& b, const std::string& name) {
  auto it = b.joints.find(name + "____head");
  return it == b.joints.end() ? Vector3d::Constant(std::nan("")) : it->second;
}

class Builder {
 public:
  explicit Builder(const Body& body) : b_(body) {}

  void vertex(const std::string& name, uint32_t v, const std::string& how) {
    set_.landmarks.push_back({name, {v}, {1.0}, how});
  }
  void mean(const std::string& name, const std::vector<uint32_t>& vs, const std::string& how) {
    set_.landmarks.push_back({name, vs, std::vector<double>(vs.size(), 1.0 / vs.size()), how});
  }
  void point(const std::string& name, const PathPoint& p, const std::string& how) {
    if (p.isVertex())
      vertex(name, p.a, how);
    else
      set_.landmarks.push_back({name, {p.a, p.b}, {1 - p.t, p.t}, how});
  }
  const Landmark* find(const std::string& name) const { return set_.findLandmark(name); }
  MeasurementSet& set() { return set_; }

 private:
  const Body& b_;
  MeasurementSet set_;
};

std::string mm(double v, int decimals = 0) {
  std::ostringstream s;
  s.precision(decimals);
  s << std::fixed << v << " mm";
  return s.str();
}

// Left-leg (or left-arm) vertices in a horizontal slab: the ring whose mean is the limb centre.
std::vector<uint32_t> legRing(const Body& b, double y, double halfHeight) {
  std::vector<uint32_t> ring;
  for (uint32_t v = 0; v < b.count(); ++v)
    if (b.p(v).x() > 1 && !b.arm[v] && std::abs(b.p(v).y() - y) <= halfHeight) ring.push_back(v);
  return ring;
}

}  // namespace

namespace {

// The vertex of a landmark found by an earlier step.
uint32_t vertexOf(const Builder& L, const char* name) { return L.find(name)->vertices[0]; }

// Head and trunk on the midline: top of head, cervicale, navel, crotch, back waist.
Status findMidline(const Body& b, Builder& L) {
  const double H = b.stature;
  auto y = [&](uint32_t v) { return b.p(v).y(); };
  auto z = [&](uint32_t v) { return b.p(v).z(); };

  BODYFIT_ASSIGN_OR_RETURN(uint32_t top,
                           best(
                               b, "top_of_head", [&](uint32_t v) { return b.midline(v); }, y));
  L.vertex("top_of_head", top, "highest vertex of the default body (on the midline)");

  const Vector3d neckBase = joint(b, "neck01");
  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t c7,
      best(
          b, "cervicale",
          [&](uint32_t v) { return b.backMidline(v) && std::abs(y(v) - neckBase.y()) < 80; },
          [&](uint32_t v) { return -std::abs(y(v) - neckBase.y()); }));
  L.vertex("cervicale", c7,
           "back-midline vertex level with the base of the neck (the head of "
           "MakeHuman's neck01 joint), i.e. the 7th cervical vertebra");

  // The navel is a pit in the front-midline profile: the vertex whose lower of the highest
  // points 30 mm above and 30 mm below stands out most, between 55 and 70 % of stature.
  auto pitDepth = [&](uint32_t v) {
    double above = -1e9, below = -1e9;
    for (uint32_t w = 0; w < b.count(); ++w) {
      if (!b.frontMidline(w) || w == v) continue;
      const double dy = y(w) - y(v);
      if (dy > 0 && dy <= 30) above = std::max(above, z(w));
      if (dy < 0 && dy >= -30) below = std::max(below, z(w));
    }
    return std::min(above, below) - z(v);
  };
  // Local minima of z along the profile: both midline neighbours (in height order) stand out.
  std::vector<uint32_t> profile;
  for (uint32_t v = 0; v < b.count(); ++v)
    if (b.frontMidline(v)) profile.push_back(v);
  std::sort(profile.begin(), profile.end(), [&](uint32_t a, uint32_t c) { return y(a) < y(c); });
  std::vector<bool> pit(b.count(), false);
  for (std::size_t k = 1; k + 1 < profile.size(); ++k)
    pit[profile[k]] = z(profile[k]) < z(profile[k - 1]) && z(profile[k]) < z(profile[k + 1]);
  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t navel,
      best(
          b, "navel", [&](uint32_t v) { return pit[v] && y(v) > 0.55 * H && y(v) < 0.70 * H; },
          pitDepth));
  L.vertex("navel", navel,
           "omphalion: the deepest pit of the front-midline profile between 55 "
           "and 70 % of stature (a local minimum of z, ranked by its depth below "
           "the highest midline points within 30 mm above and below)");

  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t crotch, best(
                           b, "crotch", [&](uint32_t v) { return b.midline(v) && y(v) < 0.6 * H; },
                           [&](uint32_t v) { return -y(v); }));
  L.vertex("crotch", crotch, "lowest midline vertex in the lower 60 % of the body (inside leg)");

  BODYFIT_ASSIGN_OR_RETURN(uint32_t backWaist,
                           best(
                               b, "back_waist", [&](uint32_t v) { return b.backMidline(v); },
                               [&](uint32_t v) { return -std::abs(y(v) - y(navel)); }));
  L.vertex("back_waist", backWaist, "back-midline vertex level with the navel");
  return Status::ok();
}

// The neck's plane (front and back points) and the head's.
Status findNeckAndHead(const Body& b, Builder& L) {
  auto y = [&](uint32_t v) { return b.p(v).y(); };
  auto z = [&](uint32_t v) { return b.p(v).z(); };
  const uint32_t c7 = vertexOf(L, "cervicale");

  BODYFIT_ASSIGN_OR_RETURN(uint32_t neckFront,
                           best(
                               b, "neck_front",
                               [&](uint32_t v) {
                                 return b.frontMidline(v) &&
                                        std::abs(b.normal[v].normalized().y()) < 0.7 &&
                                        std::abs(y(v) - y(c7)) < 60;
                               },
                               [&](uint32_t v) { return -std::abs(y(v) - y(c7)); }));
  L.vertex("neck_front", neckFront,
           "front of the neck level with the cervicale (below the "
           "larynx): front-midline vertex nearest its height whose "
           "normal is within 45 degrees of horizontal");

  // The back point of the neck plane: 20 degrees up from the front point (normal to the
  // forward-leaning neck; docs/population.md §2: a horizontal cut catches the trapezius, 430 vs
  // 339 mm). A vertex, not an angle, so the plane follows the neck of every body.
  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t neckBack,
      best(
          b, "neck_back", [&](uint32_t v) { return b.backMidline(v) && y(v) > y(neckFront); },
          [&](uint32_t v) {
            return -std::abs(y(v) -
                             (y(neckFront) + std::tan(20 * M_PI / 180) * (z(neckFront) - z(v))));
          }));
  L.vertex("neck_back", neckBack,
           "back-midline vertex where a plane through neck_front rising "
           "20 degrees towards the back meets the back of the neck");

  const Vector3d eye = joint(b, "eye.L");
  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t headBack,
      best(
          b, "head_back", [&](uint32_t v) { return b.midline(v) && y(v) > eye.y() - 40; },
          [&](uint32_t v) { return -z(v); }));
  L.vertex("head_back", headBack, "opisthocranion: most posterior midline vertex of the head");
  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t headFront,
      best(
          b, "head_front", [&](uint32_t v) { return b.frontMidline(v) && z(v) > eye.z() - 10; },
          [&](uint32_t v) { return -std::abs(y(v) - (eye.y() + 30)); }));
  L.vertex("head_front", headFront,
           "front-midline vertex 30 mm above the eye joints: just "
           "above the brow ridges");
  return Status::ok();
}

// Torso levels, left side (+x): nipple, buttock, hip.
Status findTorsoLevels(const Body& b, Builder& L) {
  const double H = b.stature;
  auto y = [&](uint32_t v) { return b.p(v).y(); };
  auto z = [&](uint32_t v) { return b.p(v).z(); };
  auto x = [&](uint32_t v) { return b.p(v).x(); };

  auto breast = b.jointVertices.find("breast.L____tail");
  if (breast == b.jointVertices.end() || breast->second.size() != 1 ||
      breast->second[0] >= b.count())
    return ruleFailed("nipple_l");
  const uint32_t nipple = breast->second[0];
  L.vertex("nipple_l", nipple, "left nipple: the vertex at the tail of MakeHuman's breast.L bone");

  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t buttock,
      best(
          b, "buttock_l",
          [&](uint32_t v) { return x(v) > 1 && !b.arm[v] && y(v) > 0.42 * H && y(v) < 0.58 * H; },
          [&](uint32_t v) { return -z(v); }));
  L.vertex("buttock_l", buttock,
           "greatest buttock protrusion: most posterior left non-arm "
           "vertex between 42 and 58 % of stature");

  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t hipL,
      best(
          b, "hip_l", [&](uint32_t v) { return !b.arm[v] && std::abs(y(v) - y(buttock)) < 60; },
          x));
  L.vertex("hip_l", hipL,
           "widest point of the hips: most lateral left non-arm vertex within "
           "60 mm of the buttock level");
  L.vertex("hip_r", b.mirror[hipL], "mirror image of hip_l");
  return Status::ok();
}

// The arms (prototype landmarks, docs/population.md §2; checked to be mirror pairs). Returns the
// sleeve path arm_length takes.
Result<std::vector<PathPoint>> findArms(const Body& b, Builder& L) {
  auto x = [&](uint32_t v) { return b.p(v).x(); };
  struct Fixed {
    const char* left;
    const char* right;
    uint32_t l, r;
    const char* how;
  };
  const Fixed arms[] = {
      {"acromion_l", "acromion_r", 8276, 1604, "lateral top of the shoulder (acromion)"},
      {"radiale_l", "radiale_r", 10056, 3388, "lateral elbow in the elbow joint plane (radiale)"},
      {"stylion_l", "stylion_r", 10438, 3771, "thumb side of the wrist joint (stylion)"}};
  for (const Fixed& f : arms) {
    if (b.mirror[f.l] != f.r || !(x(f.l) > 0))
      return Status(ErrorCode::kModelFormat, std::string(f.left) + ": template changed");
    const std::string how =
        std::string(f.how) + "; picked by hand on the template (docs/population.md, landmarks)";
    L.vertex(f.left, f.l, how);
    L.vertex(f.right, f.r, "mirror image of " + std::string(f.left));
  }
  L.mean("upper_arm_mid_l", {8276, 10056}, "midway between acromion_l and radiale_l");
  BODYFIT_ASSIGN_OR_RETURN(const std::vector<PathPoint> sleeve,
                           sleevePath(b.mesh, 8276, 10056, 10438));
  const double shortfall = (b.p(8276) - b.p(10056)).norm() + (b.p(10056) - b.p(10438)).norm() -
                           pathLength(sleeve, b.mesh);
  L.point("sleeve_end_l", sleeve.back(),
          "where ANSUR's sleeve outseam ends, short of stylion: the tape acromion_l -> radiale_l "
          "-> here is " +
              mm(shortfall, 1) +
              " shorter than the two segments on the template (ANSUR II: "
              "9.0 mm women, 10.0 mm men)");
  return sleeve;
}

// The left leg: knee, limb centres, calf, the narrowest point above the ankle.
Status findLegs(const Body& b, Builder& L) {
  auto y = [&](uint32_t v) { return b.p(v).y(); };
  auto z = [&](uint32_t v) { return b.p(v).z(); };
  auto x = [&](uint32_t v) { return b.p(v).x(); };
  const uint32_t crotch = vertexOf(L, "crotch");

  const Vector3d knee = joint(b, "lowerleg01.L");
  const Vector3d ankle = joint(b, "foot.L");
  BODYFIT_ASSIGN_OR_RETURN(
      uint32_t patella,
      best(
          b, "knee_l",
          [&](uint32_t v) { return x(v) > 1 && !b.arm[v] && std::abs(y(v) - knee.y()) < 15; }, z));
  L.vertex("knee_l", patella,
           "mid kneecap: most anterior left-leg vertex within 15 mm of the "
           "knee joint height (lowerleg01.L)");
  // Limb centres: the mean of a 50 mm band of left-leg vertices lies on the limb axis.
  L.mean("knee_centre_l", legRing(b, knee.y(), 25),
         "mean of the left-leg band within 25 mm of "
         "the knee joint height");
  const double midThigh = (y(crotch) + knee.y()) / 2;
  L.mean("thigh_centre_l", legRing(b, midThigh, 25),
         "mean of the left-leg band within 25 mm of "
         "halfway between crotch and knee");
  L.mean("ankle_centre_l", legRing(b, ankle.y() + 60, 25),
         "mean of the left-leg band within 25 "
         "mm of 60 mm above the ankle joint");
  BODYFIT_ASSIGN_OR_RETURN(uint32_t calf, best(
                                              b, "calf_l",
                                              [&](uint32_t v) {
                                                return x(v) > 1 && !b.arm[v] &&
                                                       y(v) < knee.y() - 40 &&
                                                       y(v) > ankle.y() + 60;
                                              },
                                              [&](uint32_t v) { return -z(v); }));
  L.vertex("calf_l", calf,
           "maximum calf: most posterior left-leg vertex between the ankle and "
           "knee joints");
  // Minimum girth above the ankle bones: the narrowest horizontal left-leg ring between 60 and
  // 160 mm above the ankle joint (ring width in x, a girth proxy that needs no cut).
  double narrowY = ankle.y() + 60, narrowWidth = std::numeric_limits<double>::infinity();
  for (double h = ankle.y() + 60; h <= ankle.y() + 160; h += 5) {
    const std::vector<uint32_t> ring = legRing(b, h, 4);
    if (ring.size() < 6) continue;
    double lo = 1e9, hi = -1e9;
    for (uint32_t v : ring) lo = std::min(lo, x(v)), hi = std::max(hi, x(v));
    if (hi - lo < narrowWidth) narrowWidth = hi - lo, narrowY = h;
  }
  L.mean("ankle_narrow_l", legRing(b, narrowY, 4),
         "mean of the narrowest left-leg ring between 60 and 160 mm above the ankle joint (" +
             mm(narrowY) + " above the floor)");
  return Status::ok();
}

// The measurement definitions as the landmarks' rules build them.
class Definitions {
 public:
  Definitions(const Body& b, const Builder& L, MeasurementSet& set) : b_(b), L_(L), set_(set) {}

  void height(const char* name, const char* lm, const char* what) {
    MeasurementDefinition m;
    m.name = name, m.kind = MeasurementKind::kHeight, m.a = lm, m.description = what;
    m.allowanceMm = 4;
    set_.measurements.push_back(m);
  }
  void straight(const char* name, const char* a, const char* c, double allowance,
                const char* what) {
    MeasurementDefinition m;
    m.name = name, m.kind = MeasurementKind::kEuclidean, m.a = a, m.b = c, m.description = what;
    m.allowanceMm = allowance;
    set_.measurements.push_back(m);
  }
  // `path` given: the definition takes it as it is (arm_length's, cut back by sleevePath).
  Status geodesic(const char* name, std::vector<std::string> via, bool onMidline, const char* what,
                  std::vector<PathPoint> path = {}) {
    MeasurementDefinition m;
    m.name = name, m.kind = MeasurementKind::kGeodesic, m.description = what, m.allowanceMm = 5;
    m.via = via;
    const bool given = !path.empty();
    m.path = std::move(path);
    // A path on the midline stays on its edges: they lie in the symmetry plane, where the tape
    // runs. Elsewhere the tape takes the shortest way across the faces.
    for (std::size_t k = 0; !given && k + 1 < via.size(); ++k) {
      const uint32_t from = L_.find(via[k])->vertices[0], to = L_.find(via[k + 1])->vertices[0];
      std::vector<PathPoint> leg;
      if (onMidline) {
        BODYFIT_RETURN_IF_ERROR(ensureTopology());
        BODYFIT_ASSIGN_OR_RETURN(std::vector<uint32_t> vertices,
                                 shortestPath(*topology_, b_.mesh, from, to, midline_));
        for (uint32_t v : vertices) leg.push_back({v, v, 0});
      } else {
        BODYFIT_ASSIGN_OR_RETURN(leg, shortestSurfacePath(b_.mesh, from, to));
      }
      m.path.insert(m.path.end(), leg.begin() + (m.path.empty() ? 0 : 1), leg.end());
    }
    set_.measurements.push_back(m);
    return Status::ok();
  }
  void girth(const char* name, GirthPlane plane, const char* reference, double allowance,
             const char* what, bool allLoops = false,
             MeasurementDefinition::Keep keep = MeasurementDefinition::Keep::kAll) {
    MeasurementDefinition m;
    m.name = name, m.kind = MeasurementKind::kGirth, m.plane = plane, m.reference = reference;
    m.description = what, m.allowanceMm = allowance, m.allLoops = allLoops;
    m.keep = keep;
    set_.measurements.push_back(m);
  }
  void add(const MeasurementDefinition& m) { set_.measurements.push_back(m); }

  // The template's half-edges and midline, which midline geodesics follow.
  Status ensureTopology() {
    if (topology_) return Status::ok();
    BODYFIT_ASSIGN_OR_RETURN(HalfedgeMesh topology, HalfedgeMesh::build(b_.mesh));
    topology_ = std::make_unique<HalfedgeMesh>(std::move(topology));
    midline_.resize(b_.count());
    for (uint32_t v = 0; v < b_.count(); ++v) midline_[v] = b_.midline(v);
    return Status::ok();
  }

 private:
  const Body& b_;
  const Builder& L_;
  MeasurementSet& set_;
  std::unique_ptr<HalfedgeMesh> topology_;
  std::vector<bool> midline_;
};

using N = GirthPlane::Normal;
using Keep = MeasurementDefinition::Keep;

GirthPlane horizontal(const char* origin, double offset = 0) {
  GirthPlane p;
  p.normal = N::kVertical, p.origin = origin, p.offsetMm = offset;
  return p;
}

GirthPlane axis(const char* origin, const char* from, const char* to, double offset = 0) {
  GirthPlane p;
  p.normal = N::kAxis, p.origin = origin, p.axisFrom = from, p.axisTo = to, p.offsetMm = offset;
  return p;
}

// Heights, breadths, segment lengths and the tape lengths along the surface.
Status defineLengths(Definitions& d, const std::vector<PathPoint>& sleeve) {
  d.height("stature", "top_of_head", "floor to the top of the head");
  d.height("cervicale_height", "cervicale", "floor to the 7th cervical vertebra");
  d.height("waist_height", "navel", "floor to the navel (omphalion)");
  d.height("crotch_height", "crotch", "floor to the crotch");
  d.height("knee_height", "knee_l", "floor to mid kneecap (left)");
  d.straight("shoulder_breadth", "acromion_l", "acromion_r", 4, "acromion to acromion, straight");
  d.straight("hip_breadth", "hip_l", "hip_r", 4, "widest breadth of the hips, straight");
  d.straight("upper_arm_length", "acromion_l", "radiale_l", 5, "acromion to radiale (left)");
  d.straight("forearm_length", "radiale_l", "stylion_l", 5, "radiale to stylion (left)");
  BODYFIT_RETURN_IF_ERROR(d.geodesic("arm_length", {"acromion_l", "radiale_l", "sleeve_end_l"},
                                     false,
                                     "acromion over the elbow to the wrist along the surface, "
                                     "ending where ANSUR's sleeve outseam does (left; A-pose)",
                                     sleeve));
  BODYFIT_RETURN_IF_ERROR(d.geodesic("back_waist_length", {"cervicale", "back_waist"}, true,
                                     "cervicale down the back midline to waist (navel) level"));
  BODYFIT_RETURN_IF_ERROR(d.geodesic("crotch_length", {"navel", "crotch", "back_waist"}, true,
                                     "navel through the crotch to the back waist, on the midline"));
  return Status::ok();
}

// The girths, then body mass.
void defineGirths(Definitions& d) {
  GirthPlane head;
  head.normal = N::kThrough, head.origin = "head_front", head.through = "head_back";
  d.girth("head_circumference", head, "head_front", 4,
          "through the point above the brow ridges and the back of the head");
  GirthPlane neck;
  neck.normal = N::kThrough, neck.origin = "neck_front", neck.through = "neck_back";
  d.girth("neck_circumference", neck, "neck_front", 4,
          "just below the larynx, in the plane through neck_front and neck_back (normal to the "
          "neck; a horizontal cut catches the trapezius)");
  d.girth("shoulder_circumference", horizontal("acromion_l", -60), "acromion_l", 9,
          "horizontal around both deltoids, 60 mm below the acromion (A-pose)", true);
  d.girth("chest_circumference", horizontal("nipple_l"), "nipple_l", 9,
          "horizontal at nipple level, torso loop only (arm points dropped)", false, Keep::kTorso);
  d.girth("waist_circumference", horizontal("navel"), "navel", 9,
          "horizontal at the navel (ANSUR's omphalion waist, not ISO's natural waist)");
  d.girth("hip_circumference", horizontal("buttock_l"), "buttock_l", 9,
          "horizontal at the greatest buttock protrusion");
  d.girth("thigh_circumference", axis("crotch", "thigh_centre_l", "knee_centre_l", 20),
          "thigh_centre_l", 9,
          "20 mm below the crotch, normal to the thigh axis (left; where the "
          "thighs touch the tape closes along the midline)",
          false, Keep::kLeft);
  d.girth("calf_circumference", axis("calf_l", "knee_centre_l", "ankle_centre_l"), "calf_l", 4,
          "maximum calf, normal to the lower-leg axis (left)");
  d.girth("ankle_circumference", axis("ankle_narrow_l", "knee_centre_l", "ankle_centre_l"),
          "ankle_narrow_l", 4, "minimum girth above the ankle bones, normal to the lower-leg axis");
  d.girth("upper_arm_circumference", axis("upper_arm_mid_l", "acromion_l", "radiale_l"),
          "upper_arm_mid_l", 4,
          "relaxed, midway acromion-radiale, normal to the arm (left; arm "
          "surface only)",
          false, Keep::kArm);
  d.girth("wrist_circumference", axis("stylion_l", "radiale_l", "stylion_l"), "stylion_l", 4,
          "at the wrist bone, normal to the forearm axis (left)");
  MeasurementDefinition mass;
  mass.name = "body_mass", mass.kind = MeasurementKind::kVolume, mass.allowanceMm = 1;
  mass.description = "mesh volume times density, kg (density calibrated on the population)";
  mass.densityKgPerM3 = 1000;
  d.add(mass);
}

}  // namespace

Result<MeasurementSet> findDefinitions(const BodyBasis& basis, const std::string& packageDir) {
  BODYFIT_ASSIGN_OR_RETURN(Body b, loadBody(basis, packageDir));
  Builder L(b);
  BODYFIT_RETURN_IF_ERROR(findMidline(b, L));
  BODYFIT_RETURN_IF_ERROR(findNeckAndHead(b, L));
  BODYFIT_RETURN_IF_ERROR(findTorsoLevels(b, L));
  BODYFIT_ASSIGN_OR_RETURN(const std::vector<PathPoint> sleeve, findArms(b, L));
  BODYFIT_RETURN_IF_ERROR(findLegs(b, L));

  // --- Measurements, in docs/measurements.md §1 order
  // ---------------------------------------------------
  MeasurementSet& set = L.set();
  set.vertexCount = b.count();
  set.armVertices.clear();
  for (uint32_t v = 0; v < b.count(); ++v)
    if (b.arm[v]) set.armVertices.push_back(v);
  Definitions d(b, L, set);
  BODYFIT_RETURN_IF_ERROR(d.ensureTopology());
  BODYFIT_RETURN_IF_ERROR(defineLengths(d, sleeve));
  defineGirths(d);

  // The plausible range of each measurement, what an estimate accepts: ANSUR II's extremes over
  // both sexes (data/ansur2_stats.json) widened to 0.7 × min and 1.35 × max (so a 2.10 m stature
  // or a 1.60 m waist is accepted, a 3 m stature is not); upper_arm_circumference (not in ANSUR)
  // from the MakeHuman population's range.
  static const struct {
    const char* name;
    double min, max;
  } kRanges[] = {
      {"stature", 986, 2690},
      {"cervicale_height", 829, 2346},
      {"waist_height", 564, 1681},
      {"crotch_height", 427, 1392},
      {"knee_height", 242, 826},
      {"shoulder_breadth", 198, 660},
      {"hip_breadth", 185, 639},
      {"upper_arm_length", 174, 531},
      {"forearm_length", 118, 443},
      {"arm_length", 287, 957},
      {"back_waist_length", 242, 807},
      {"crotch_length", 331, 1079},
      {"head_circumference", 350, 857},
      {"neck_circumference", 193, 694},
      {"shoulder_circumference", 596, 1908},
      {"chest_circumference", 487, 1983},
      {"waist_circumference", 428, 1862},
      {"hip_circumference", 516, 1810},
      {"thigh_circumference", 288, 1175},
      {"calf_circumference", 186, 706},
      {"ankle_circumference", 109, 396},
      {"upper_arm_circumference", 150, 600},
      {"wrist_circumference", 87, 292},
      {"body_mass", 25, 195},
  };
  for (const auto& r : kRanges) {
    const int i = set.measurementIndex(r.name);
    if (i >= 0)
      set.measurements[static_cast<std::size_t>(i)].plausibleRange = PlausibleRange{r.min, r.max};
  }

  set.provenance = "landmarks found by `bodyfit find-landmarks` on the MakeHuman template; " +
                   basis.provenance();
  return set;
}

}  // namespace bodyfit::landmarks
