// The JSON form of a MeasurementSet (data/measurements.json): parsed defensively (it may come
// from a model file), written deterministically (the committed file is what the tool writes).
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "bodyfit/measure.h"

namespace bodyfit {
namespace {

using nlohmann::json;
using ordered_json = nlohmann::ordered_json;

constexpr int kFormatVersion = 1;

Status bad(const std::string& what) {
  return Status(ErrorCode::kModelFormat, "measurement definitions: " + what);
}

const struct {
  MeasurementKind kind;
  const char* name;
} kKinds[] = {{MeasurementKind::kHeight, "height"},
              {MeasurementKind::kEuclidean, "euclidean"},
              {MeasurementKind::kGeodesic, "geodesic"},
              {MeasurementKind::kGirth, "girth"},
              {MeasurementKind::kVolume, "volume"}};

const struct {
  MeasurementDefinition::Keep keep;
  const char* name;
} kKeeps[] = {{MeasurementDefinition::Keep::kAll, "all"},
              {MeasurementDefinition::Keep::kTorso, "torso"},
              {MeasurementDefinition::Keep::kArm, "arm"},
              {MeasurementDefinition::Keep::kLeft, "left"}};

const struct {
  GirthPlane::Normal normal;
  const char* name;
} kNormals[] = {{GirthPlane::Normal::kVertical, "vertical"},
                {GirthPlane::Normal::kAxis, "axis"},
                {GirthPlane::Normal::kThrough, "through"}};

// An unsigned integer that fits a vertex id (a larger one would wrap into a valid-looking id).
bool isVertexId(const json& v) {
  return v.is_number_unsigned() && v.get<uint64_t>() <= std::numeric_limits<uint32_t>::max();
}

// Typed field access that never throws: a missing or mistyped field is an error naming it.
class Fields {
 public:
  Fields(const json& obj, std::string where) : obj_(obj), where_(std::move(where)) {}
  Status string(const char* key, std::string& out, bool required = true) const {
    auto it = obj_.find(key);
    if (it == obj_.end()) return required ? missing(key) : Status::ok();
    if (!it->is_string()) return bad(where_ + "." + key + " must be a string");
    out = it->get<std::string>();
    return Status::ok();
  }
  Status number(const char* key, double& out, bool required = true) const {
    auto it = obj_.find(key);
    if (it == obj_.end()) return required ? missing(key) : Status::ok();
    if (!it->is_number() || !std::isfinite(it->get<double>()))
      return bad(where_ + "." + key + " must be a finite number");
    out = it->get<double>();
    return Status::ok();
  }
  Status boolean(const char* key, bool& out) const {
    auto it = obj_.find(key);
    if (it == obj_.end()) return Status::ok();
    if (!it->is_boolean()) return bad(where_ + "." + key + " must be true or false");
    out = it->get<bool>();
    return Status::ok();
  }
  template <typename T>
  Status numbers(const char* key, std::vector<T>& out, bool required = true) const {
    auto it = obj_.find(key);
    if (it == obj_.end()) return required ? missing(key) : Status::ok();
    if (!it->is_array()) return bad(where_ + "." + key + " must be an array");
    for (const json& v : *it) {
      if (!v.is_number()) return bad(where_ + "." + key + " must hold numbers");
      if constexpr (std::is_integral_v<T>) {
        if (!isVertexId(v)) return bad(where_ + "." + key + " must hold vertex ids");
      }
      out.push_back(v.get<T>());
    }
    return Status::ok();
  }
  // A surface path: each point a vertex id, or [a, b, t] for (1 − t)·p[a] + t·p[b] on edge a–b.
  Status path(const char* key, std::vector<PathPoint>& out) const {
    auto it = obj_.find(key);
    if (it == obj_.end()) return missing(key);
    if (!it->is_array()) return bad(where_ + "." + key + " must be an array");
    for (const json& v : *it) {
      if (isVertexId(v)) {
        const uint32_t id = v.get<uint32_t>();
        out.push_back({id, id, 0});
      } else if (v.is_array() && v.size() == 3 && isVertexId(v[0]) && isVertexId(v[1]) &&
                 v[2].is_number() && v[2].get<double>() >= 0 && v[2].get<double>() <= 1) {
        out.push_back({v[0].get<uint32_t>(), v[1].get<uint32_t>(), v[2].get<double>()});
      } else {
        return bad(where_ + "." + key +
                   " must hold vertex ids or [a, b, t] edge points, t in [0, 1]");
      }
    }
    return Status::ok();
  }
  Status strings(const char* key, std::vector<std::string>& out) const {
    auto it = obj_.find(key);
    if (it == obj_.end()) return Status::ok();
    if (!it->is_array()) return bad(where_ + "." + key + " must be an array");
    for (const json& v : *it) {
      if (!v.is_string()) return bad(where_ + "." + key + " must hold strings");
      out.push_back(v.get<std::string>());
    }
    return Status::ok();
  }

 private:
  Status missing(const char* key) const { return bad(where_ + " lacks '" + key + "'"); }
  const json& obj_;
  std::string where_;
};

// Out of line ([[gnu::noinline]], and wasm/CMakeLists.txt's inlining limit), as readArmVertices:
// V8 compiles a wasm function whole, and a hot one again, whole, with its optimising compiler;
// out of line, what a hot loop makes it recompile is a small function, not fromJson (10 KB of
// wasm; 30 KB with the loops inlined).
[[gnu::noinline]] Status parseLandmark(const json& j, Landmark& l) {
  if (!j.is_object()) return bad("a landmark is not an object");
  Fields f(j, "landmark");
  BODYFIT_RETURN_IF_ERROR(f.string("name", l.name));
  Fields g(j, "landmark '" + l.name + "'");
  BODYFIT_RETURN_IF_ERROR(g.numbers("vertices", l.vertices));
  BODYFIT_RETURN_IF_ERROR(g.numbers("weights", l.weights));
  BODYFIT_RETURN_IF_ERROR(g.string("how", l.how, false));
  return Status::ok();
}

[[gnu::noinline]] Status parseMeasurement(const json& j, MeasurementDefinition& m) {
  if (!j.is_object()) return bad("a measurement is not an object");
  BODYFIT_RETURN_IF_ERROR(Fields(j, "measurement").string("name", m.name));
  Fields f(j, "measurement '" + m.name + "'");
  std::string kind;
  BODYFIT_RETURN_IF_ERROR(f.string("kind", kind));
  bool known = false;
  for (const auto& k : kKinds)
    if (kind == k.name) m.kind = k.kind, known = true;
  if (!known) return bad("measurement '" + m.name + "' has unknown kind '" + kind + "'");
  BODYFIT_RETURN_IF_ERROR(f.string("description", m.description, false));
  BODYFIT_RETURN_IF_ERROR(f.number("allowance_mm", m.allowanceMm, false));
  if (auto it = j.find("plausible_range"); it != j.end()) {
    const bool pair = it->is_array() && it->size() == 2 && (*it)[0].is_number() &&
                      (*it)[1].is_number() && std::isfinite((*it)[0].get<double>()) &&
                      std::isfinite((*it)[1].get<double>());
    if (!pair || !((*it)[0].get<double>() < (*it)[1].get<double>()))
      return bad("measurement '" + m.name +
                 "'.plausible_range must be [min, max], finite, min < max");
    m.plausibleRange = PlausibleRange{(*it)[0].get<double>(), (*it)[1].get<double>()};
  }
  switch (m.kind) {
    case MeasurementKind::kHeight:
      return f.string("landmark", m.a);
    case MeasurementKind::kEuclidean:
      BODYFIT_RETURN_IF_ERROR(f.string("from", m.a));
      return f.string("to", m.b);
    case MeasurementKind::kGeodesic:
      BODYFIT_RETURN_IF_ERROR(f.strings("via", m.via));
      return f.path("path", m.path);
    case MeasurementKind::kVolume:
      return f.number("density_kg_m3", m.densityKgPerM3);
    case MeasurementKind::kGirth: {
      auto it = j.find("plane");
      if (it == j.end() || !it->is_object()) return bad("girth '" + m.name + "' lacks 'plane'");
      Fields p(*it, "girth '" + m.name + "'.plane");
      std::string normal;
      BODYFIT_RETURN_IF_ERROR(p.string("normal", normal));
      known = false;
      for (const auto& n : kNormals)
        if (normal == n.name) m.plane.normal = n.normal, known = true;
      if (!known) return bad("girth '" + m.name + "' has unknown normal '" + normal + "'");
      BODYFIT_RETURN_IF_ERROR(p.string("origin", m.plane.origin));
      BODYFIT_RETURN_IF_ERROR(p.string("axis_from", m.plane.axisFrom, false));
      BODYFIT_RETURN_IF_ERROR(p.string("axis_to", m.plane.axisTo, false));
      BODYFIT_RETURN_IF_ERROR(p.string("through", m.plane.through, false));
      BODYFIT_RETURN_IF_ERROR(p.number("tilt_deg", m.plane.tiltDegrees, false));
      BODYFIT_RETURN_IF_ERROR(p.number("offset_mm", m.plane.offsetMm, false));
      BODYFIT_RETURN_IF_ERROR(f.string("reference", m.reference));
      BODYFIT_RETURN_IF_ERROR(f.boolean("all_loops", m.allLoops));
      std::string keep = "all";
      BODYFIT_RETURN_IF_ERROR(f.string("keep", keep, false));
      for (const auto& k : kKeeps)
        if (keep == k.name) {
          m.keep = k.keep;
          return Status::ok();
        }
      return bad("girth '" + m.name + "' has unknown keep '" + keep + "'");
    }
  }
  return Status::ok();
}

// The landmark names a measurement refers to.
std::vector<std::string> referencedLandmarks(const MeasurementDefinition& m) {
  switch (m.kind) {
    case MeasurementKind::kHeight:
      return {m.a};
    case MeasurementKind::kEuclidean:
      return {m.a, m.b};
    case MeasurementKind::kGirth: {
      std::vector<std::string> names = {m.plane.origin, m.reference};
      if (m.plane.normal == GirthPlane::Normal::kAxis) {
        names.push_back(m.plane.axisFrom);
        names.push_back(m.plane.axisTo);
      }
      if (m.plane.normal == GirthPlane::Normal::kThrough) names.push_back(m.plane.through);
      return names;
    }
    default:
      return {};
  }
}

// Arm vertices as inclusive ranges [first, last]: compact, and readable in the file.
[[gnu::noinline]] Status readArmVertices(const json& doc, MeasurementSet& set) {
  if (!doc.contains("arm_vertices")) return Status::ok();
  if (!doc["arm_vertices"].is_array()) return bad("arm_vertices must be an array of ranges");
  for (const json& r : doc["arm_vertices"]) {
    if (!r.is_array() || r.size() != 2 || !r[0].is_number_unsigned() ||
        !r[1].is_number_unsigned() || r[0].get<uint64_t>() > r[1].get<uint64_t>() ||
        r[1].get<uint64_t>() >= set.vertexCount ||
        (!set.armVertices.empty() && r[0].get<uint64_t>() <= set.armVertices.back()))
      return bad("arm_vertices must be ascending [first, last] ranges of vertex ids");
    for (uint32_t v = r[0].get<uint32_t>(); v <= r[1].get<uint32_t>(); ++v)
      set.armVertices.push_back(v);
  }
  return Status::ok();
}

}  // namespace

const char* measurementKindName(MeasurementKind kind) {
  for (const auto& k : kKinds)
    if (k.kind == kind) return k.name;
  return "unknown";
}

int MeasurementSet::landmarkIndex(const std::string& name) const {
  for (std::size_t i = 0; i < landmarks.size(); ++i)
    if (landmarks[i].name == name) return static_cast<int>(i);
  return -1;
}

const Landmark* MeasurementSet::findLandmark(const std::string& name) const {
  const int i = landmarkIndex(name);
  return i < 0 ? nullptr : &landmarks[static_cast<std::size_t>(i)];
}

int MeasurementSet::measurementIndex(const std::string& name) const {
  for (std::size_t i = 0; i < measurements.size(); ++i)
    if (measurements[i].name == name) return static_cast<int>(i);
  return -1;
}

Result<MeasurementSet> MeasurementSet::fromJson(const std::string& text) {
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object()) return bad("not a JSON object");
  Fields top(doc, "definitions");
  double version = 0, vertexCount = 0;
  BODYFIT_RETURN_IF_ERROR(top.number("version", version));
  if (version != kFormatVersion)
    return Status(ErrorCode::kModelVersion, "measurement definitions: version " +
                                                std::to_string(version) + ", this build reads " +
                                                std::to_string(kFormatVersion));
  MeasurementSet set;
  BODYFIT_RETURN_IF_ERROR(top.number("vertex_count", vertexCount));
  if (vertexCount < 1 || vertexCount > 1e8) return bad("vertex_count out of range");
  set.vertexCount = static_cast<uint32_t>(vertexCount);
  BODYFIT_RETURN_IF_ERROR(top.string("provenance", set.provenance, false));

  const json& landmarks = doc.contains("landmarks") ? doc["landmarks"] : json();
  const json& measurements = doc.contains("measurements") ? doc["measurements"] : json();
  if (!landmarks.is_array() || !measurements.is_array())
    return bad("needs 'landmarks' and 'measurements' arrays");
  std::set<std::string> landmarkNames;
  for (const json& j : landmarks) {
    Landmark l;
    BODYFIT_RETURN_IF_ERROR(parseLandmark(j, l));
    if (l.vertices.empty() || l.vertices.size() != l.weights.size())
      return bad("landmark '" + l.name + "' needs as many weights as vertices (at least one)");
    double sum = 0;
    for (std::size_t k = 0; k < l.vertices.size(); ++k) {
      if (l.vertices[k] >= set.vertexCount)
        return bad("landmark '" + l.name + "' uses vertex " + std::to_string(l.vertices[k]) +
                   " of a " + std::to_string(set.vertexCount) + "-vertex template");
      sum += l.weights[k];
    }
    if (std::abs(sum - 1) > 1e-9) return bad("landmark '" + l.name + "' weights do not sum to 1");
    if (!landmarkNames.insert(l.name).second) return bad("landmark '" + l.name + "' twice");
    set.landmarks.push_back(std::move(l));
  }
  std::set<std::string> names;
  for (const json& j : measurements) {
    MeasurementDefinition m;
    BODYFIT_RETURN_IF_ERROR(parseMeasurement(j, m));
    if (!names.insert(m.name).second) return bad("measurement '" + m.name + "' twice");
    for (const std::string& l : referencedLandmarks(m))
      if (!landmarkNames.count(l))
        return bad("measurement '" + m.name + "' refers to unknown landmark '" + l + "'");
    if (m.kind == MeasurementKind::kGeodesic) {
      if (m.path.size() < 2) return bad("geodesic '" + m.name + "' needs a path of 2+ points");
      for (const PathPoint& p : m.path)
        if (p.a >= set.vertexCount || p.b >= set.vertexCount)
          return bad("geodesic '" + m.name + "' vertex out of range");
    }
    if (m.kind == MeasurementKind::kVolume && !(m.densityKgPerM3 > 0))
      return bad("volume '" + m.name + "' needs a positive density");
    set.measurements.push_back(std::move(m));
  }
  BODYFIT_RETURN_IF_ERROR(readArmVertices(doc, set));
  return set;
}

std::string MeasurementSet::toJson() const {
  ordered_json doc;
  doc["format"] = "bodyfit measurement definitions";
  doc["version"] = kFormatVersion;
  doc["vertex_count"] = vertexCount;
  doc["provenance"] = provenance;
  doc["landmarks"] = ordered_json::array();
  for (const Landmark& l : landmarks)
    doc["landmarks"].push_back(
        {{"name", l.name}, {"vertices", l.vertices}, {"weights", l.weights}, {"how", l.how}});
  doc["measurements"] = ordered_json::array();
  for (const MeasurementDefinition& m : measurements) {
    ordered_json j = {{"name", m.name},
                      {"kind", measurementKindName(m.kind)},
                      {"description", m.description},
                      {"allowance_mm", m.allowanceMm}};
    if (m.plausibleRange) j["plausible_range"] = {m.plausibleRange->min, m.plausibleRange->max};
    switch (m.kind) {
      case MeasurementKind::kHeight:
        j["landmark"] = m.a;
        break;
      case MeasurementKind::kEuclidean:
        j["from"] = m.a;
        j["to"] = m.b;
        break;
      case MeasurementKind::kGeodesic:
        j["via"] = m.via;
        j["path"] = ordered_json::array();
        for (const PathPoint& p : m.path) {
          if (p.isVertex())
            j["path"].push_back(p.a);
          else
            j["path"].push_back({p.a, p.b, p.t});
        }
        break;
      case MeasurementKind::kVolume:
        j["density_kg_m3"] = m.densityKgPerM3;
        break;
      case MeasurementKind::kGirth: {
        ordered_json p;
        for (const auto& n : kNormals)
          if (n.normal == m.plane.normal) p["normal"] = n.name;
        p["origin"] = m.plane.origin;
        if (m.plane.normal == GirthPlane::Normal::kAxis) {
          p["axis_from"] = m.plane.axisFrom;
          p["axis_to"] = m.plane.axisTo;
        }
        if (m.plane.normal == GirthPlane::Normal::kThrough) p["through"] = m.plane.through;
        if (m.plane.tiltDegrees != 0) p["tilt_deg"] = m.plane.tiltDegrees;
        if (m.plane.offsetMm != 0) p["offset_mm"] = m.plane.offsetMm;
        j["plane"] = p;
        j["reference"] = m.reference;
        j["all_loops"] = m.allLoops;
        for (const auto& k : kKeeps)
          if (k.keep == m.keep) j["keep"] = k.name;
        break;
      }
    }
    doc["measurements"].push_back(j);
  }
  ordered_json ranges = ordered_json::array();
  for (std::size_t i = 0; i < armVertices.size();) {
    std::size_t j = i;
    while (j + 1 < armVertices.size() && armVertices[j + 1] == armVertices[j] + 1) ++j;
    ranges.push_back({armVertices[i], armVertices[j]});
    i = j + 1;
  }
  doc["arm_vertices"] = ranges;
  return doc.dump(1) + "\n";
}

}  // namespace bodyfit
