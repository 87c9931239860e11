#include "bodyfit/body_basis.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bodyfit/mesh_codec.h"
#include "io/byte_io.h"

namespace bodyfit {
namespace {

constexpr char kMagic[8] = {'B', 'F', 'B', 'A', 'S', 'I', 'S', 0};
constexpr io::ContainerFormat kFormat = {"body basis", "a bodyfit body basis", kMagic,
                                         kBodyBasisVersion};
using nlohmann::json;

Status formatError(const std::string& what) { return io::formatError(kFormat, what); }

std::string formatRange(const SliderInfo& s) {
  std::ostringstream out;
  out << "[" << s.min << ", " << s.max << "]";
  return out.str();
}

// Complete slider values: defaults overridden by what the caller gave.
std::map<std::string, double> withDefaults(const std::vector<SliderInfo>& sliders,
                                           const SliderValues& values) {
  std::map<std::string, double> all;
  for (const SliderInfo& s : sliders) all[s.name] = s.defaultValue;
  for (const auto& [name, v] : values) all[name] = v;
  return all;
}

}  // namespace

void alignToFloor(Mesh& mesh) {
  if (mesh.vertexCount() == 0) return;
  const BoundingBox box = boundingBox(mesh);
  const Eigen::Vector3d shift(-box.center().x(), -box.min.y(), -box.center().z());
  for (std::size_t i = 0; i < mesh.vertexCount(); ++i) mesh.setVertex(i, mesh.vertex(i) + shift);
}

Result<BodyBasis> BodyBasis::fromParts(Parts parts) {
  BODYFIT_RETURN_IF_ERROR(validateMeshData(parts.templateMesh));
  const std::size_t n = parts.templateMesh.vertexCount();
  if (parts.mirror.size() != n)
    return formatError("mirror map has " + std::to_string(parts.mirror.size()) + " entries for " +
                       std::to_string(n) + " vertices");
  for (std::size_t i = 0; i < n; ++i)
    if (parts.mirror[i] >= n || parts.mirror[parts.mirror[i]] != i)
      return formatError("mirror map is not an involution at vertex " + std::to_string(i));
  for (const SliderInfo& s : parts.sliders)
    if (!(s.min < s.max) || !(s.defaultValue >= s.min && s.defaultValue <= s.max))
      return formatError("slider '" + s.name + "' has an empty range or a default outside it");
  if (!(parts.offsetScaleMm > 0 && std::isfinite(parts.offsetScaleMm)))
    return formatError("offset scale must be positive");
  for (const MorphTarget& t : parts.targets) {
    if (t.offsets.size() != 3 * t.vertices.size())
      return formatError("target '" + t.name + "' has " + std::to_string(t.offsets.size()) +
                         " offsets for " + std::to_string(t.vertices.size()) + " vertices");
    for (std::size_t k = 0; k < t.vertices.size(); ++k)
      if (t.vertices[k] >= n || (k > 0 && t.vertices[k] <= t.vertices[k - 1]))
        return formatError("target '" + t.name + "' has vertex ids out of range or unsorted");
    for (uint32_t f : t.factorIds)
      if (f >= parts.factors.size())
        return formatError("target '" + t.name + "' names factor " + std::to_string(f) + " of " +
                           std::to_string(parts.factors.size()));
  }
  // Every factor must be computable from the sliders (catches importer bugs at load time).
  auto probe = evaluateFactors(parts.factors, withDefaults(parts.sliders, {}));
  if (!probe.isOk()) return formatError(probe.status().message());
  return BodyBasis(std::move(parts));
}

std::vector<uint8_t> BodyBasis::toBytes() const {
  json header;
  header["units"] = "mm";
  header["vertices"] = parts_.templateMesh.vertexCount();
  header["triangles"] = parts_.templateMesh.triangleCount();
  header["offset_scale_mm"] = parts_.offsetScaleMm;
  header["provenance"] = parts_.provenance;
  header["factors"] = parts_.factors;
  json sliders = json::array();
  for (const SliderInfo& s : parts_.sliders)
    sliders.push_back({{"name", s.name},
                       {"group", s.group},
                       {"min", s.min},
                       {"max", s.max},
                       {"default", s.defaultValue}});
  header["sliders"] = sliders;
  json targets = json::array();
  for (const MorphTarget& t : parts_.targets)
    targets.push_back({{"name", t.name}, {"factors", t.factorIds}, {"count", t.vertices.size()}});
  header["targets"] = targets;
  const std::string text = header.dump();

  io::ByteWriter w;
  w.putMagicAndVersion(kFormat);
  w.put(static_cast<uint32_t>(text.size()));
  w.putBytes(text.data(), text.size());
  w.alignTo4();
  w.putArray(parts_.templateMesh.positions);
  w.putArray(parts_.templateMesh.indices);
  w.putArray(parts_.mirror);
  for (const MorphTarget& t : parts_.targets) {
    w.putArray(t.vertices);
    w.putArray(t.offsets);
    w.alignTo4();
  }
  return w.finishWithChecksum();
}

Result<BodyBasis> BodyBasis::fromBytes(const uint8_t* data, std::size_t size) {
  BODYFIT_ASSIGN_OR_RETURN(io::ByteReader r, io::openContainer(data, size, kFormat));
  if (!io::checksumMatches(data, size)) return formatError("checksum mismatch (corrupt bytes)");
  uint32_t headerBytes = 0;
  std::string text;
  if (!r.get(headerBytes) || !r.getString(headerBytes, text) || !r.alignTo4())
    return formatError("truncated header");
  const json header = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (header.is_discarded() || !header.is_object()) return formatError("header is not JSON");

  Parts parts;
  std::size_t vertexCount = 0, triangleCount = 0;
  // The header comes from a file: read every field defensively, never let json throw.
  auto getSize = [&](const json& obj, const char* key, std::size_t& out) {
    auto it = obj.find(key);
    if (it == obj.end() || !it->is_number_unsigned()) return false;
    out = it->get<std::size_t>();
    return true;
  };
  auto getString = [&](const json& obj, const char* key, std::string& out) {
    auto it = obj.find(key);
    if (it == obj.end() || !it->is_string()) return false;
    out = it->get<std::string>();
    return true;
  };
  auto getNumber = [&](const json& obj, const char* key, double& out) {
    auto it = obj.find(key);
    if (it == obj.end() || !it->is_number()) return false;
    out = it->get<double>();
    return true;
  };
  if (!getSize(header, "vertices", vertexCount) || !getSize(header, "triangles", triangleCount) ||
      !getNumber(header, "offset_scale_mm", parts.offsetScaleMm))
    return formatError("header lacks vertices / triangles / offset_scale_mm");
  getString(header, "provenance", parts.provenance);
  const json& factors = header.value("factors", json());
  const json& sliders = header.value("sliders", json());
  const json& targets = header.value("targets", json());
  if (!factors.is_array() || !sliders.is_array() || !targets.is_array())
    return formatError("header lacks factors / sliders / targets arrays");
  for (const json& f : factors) {
    if (!f.is_string()) return formatError("a factor name is not a string");
    parts.factors.push_back(f.get<std::string>());
  }
  for (const json& s : sliders) {
    SliderInfo info;
    if (!s.is_object() || !getString(s, "name", info.name) || !getString(s, "group", info.group) ||
        !getNumber(s, "min", info.min) || !getNumber(s, "max", info.max) ||
        !getNumber(s, "default", info.defaultValue))
      return formatError("a slider entry lacks name / group / min / max / default");
    parts.sliders.push_back(std::move(info));
  }
  if (!r.getArray(3 * vertexCount, parts.templateMesh.positions) ||
      !r.getArray(3 * triangleCount, parts.templateMesh.indices) ||
      !r.getArray(vertexCount, parts.mirror))
    return formatError("truncated template arrays");
  for (const json& t : targets) {
    MorphTarget target;
    std::size_t count = 0;
    const json& ids = t.is_object() ? t.value("factors", json()) : json();
    if (!t.is_object() || !getString(t, "name", target.name) || !getSize(t, "count", count) ||
        !ids.is_array())
      return formatError("a target entry lacks name / count / factors");
    for (const json& id : ids) {
      if (!id.is_number_unsigned()) return formatError("target '" + target.name + "' factor ids");
      target.factorIds.push_back(id.get<uint32_t>());
    }
    if (!r.getArray(count, target.vertices) || !r.getArray(3 * count, target.offsets) ||
        !r.alignTo4())
      return formatError("truncated at target '" + target.name + "'");
    parts.targets.push_back(std::move(target));
  }
  if (r.remaining() != 0)
    return formatError(std::to_string(r.remaining()) + " unexpected bytes after the last target");
  return fromParts(std::move(parts));
}

Status BodyBasis::checkSliders(const SliderValues& values) const {
  for (const auto& [name, v] : values) {
    const SliderInfo* info = nullptr;
    for (const SliderInfo& s : parts_.sliders)
      if (s.name == name) info = &s;
    if (info == nullptr) {
      std::string names;
      for (const SliderInfo& s : parts_.sliders)
        names += (names.empty() ? "" : ", ") + s.name + " " + formatRange(s);
      return Status(ErrorCode::kInvalidArgument,
                    "unknown slider '" + name + "'; valid sliders: " + names);
    }
    if (!std::isfinite(v) || v < info->min || v > info->max) {
      std::ostringstream msg;
      msg << "slider '" << name << "' = " << v << " is outside its range " << formatRange(*info);
      return Status(ErrorCode::kInvalidArgument, msg.str());
    }
  }
  return Status::ok();
}

Result<std::vector<double>> BodyBasis::targetWeights(const SliderValues& values) const {
  BODYFIT_RETURN_IF_ERROR(checkSliders(values));
  BODYFIT_ASSIGN_OR_RETURN(std::vector<double> factorValues,
                           evaluateFactors(parts_.factors, withDefaults(parts_.sliders, values)));
  std::vector<double> weights;
  weights.reserve(parts_.targets.size());
  for (const MorphTarget& t : parts_.targets) {
    double w = t.factorIds.empty() ? 0.0 : 1.0;
    for (uint32_t f : t.factorIds) w *= factorValues[f];
    weights.push_back(w);
  }
  return weights;
}

Result<Mesh> BodyBasis::build(const SliderValues& values) const {
  BODYFIT_ASSIGN_OR_RETURN(std::vector<double> weights, targetWeights(values));
  const Mesh& base = parts_.templateMesh;
  std::vector<double> acc(base.positions.begin(), base.positions.end());
  for (std::size_t t = 0; t < parts_.targets.size(); ++t) {
    if (weights[t] == 0) continue;
    const MorphTarget& target = parts_.targets[t];
    const double s = weights[t] * parts_.offsetScaleMm;
    for (std::size_t k = 0; k < target.vertices.size(); ++k) {
      double* p = &acc[3 * target.vertices[k]];
      for (int c = 0; c < 3; ++c) p[c] += s * target.offsets[3 * k + c];
    }
  }
  Mesh body{std::vector<float>(acc.begin(), acc.end()), base.indices};
  alignToFloor(body);
  return body;
}

Mesh BodyBasis::alignedTemplate() const {
  Mesh mesh = parts_.templateMesh;
  alignToFloor(mesh);
  return mesh;
}

}  // namespace bodyfit
