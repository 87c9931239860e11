// The `bodyfit-sizechart/1` loader (docs/size-charts.md): every field checked against the format
// and the sizing model's catalogue before anything reaches the engine. Errors name the exact field.
#include <cmath>

#include "bodyfit/sizing.h"
#include "sizing/json_fields.h"

namespace bodyfit {
namespace {

using sizing::child;
using sizing::FieldError;
using sizing::formatNumber;
using sizing::item;
using sizing::json;

constexpr const char* kFormat = "bodyfit-sizechart/1";
const FieldError kError(ErrorCode::kSizeChart);
constexpr std::size_t kMaxSizes = 64, kMaxDimensions = 16, kMaxLabel = 40;

struct Unit {
  const char* name;
  double mm;  // millimetres per unit
};
constexpr Unit kUnits[] = {{"mm", 1.0}, {"cm", 10.0}, {"in", 25.4}};
const char* const kSexes[] = {"female", "male", "unisex"};
const char* const kGroups[] = {"regular", "petite", "plus", "tall", "big", "maternity"};

template <std::size_t N>
Status oneOf(const std::string& value, const char* const (&allowed)[N], const std::string& path) {
  std::string list;
  for (const char* a : allowed) {
    if (value == a) return Status::ok();
    list += (list.empty() ? "" : ", ") + std::string(a);
  }
  return kError.at(path, "'" + value + "' is not one of " + list);
}

std::string intervalText(const BodyInterval& v, double perUnit) {
  auto end = [&](const std::optional<double>& x) {
    return x ? formatNumber(*x / perUnit) : "null";
  };
  return "[" + end(v.lo) + ", " + end(v.hi) + "]";
}

Result<ChartDimension> readDimension(const json& j, const std::string& path,
                                     const SizingModel& model) {
  if (!j.is_object()) return kError.at(path, "must be an object");
  static const char* const kKeys[] = {"measurement", "role", "weight", "definition_note"};
  BODYFIT_RETURN_IF_ERROR(sizing::onlyKeys(j, path, kKeys, kError));
  ChartDimension d;
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, path, "measurement", d.measurement, kError));
  const int index = model.index(d.measurement);
  if (index < 0) {
    std::string known;
    for (const SizingMeasurement& m : model.measurements())
      known += (known.empty() ? "" : ", ") + m.name;
    return kError.at(child(path, "measurement"),
                     "unknown measurement '" + d.measurement + "' (known: " + known + ")");
  }
  if (model.measurements()[static_cast<std::size_t>(index)].unit != "mm")
    return kError.at(child(path, "measurement"), "'" + d.measurement + "' is not a length");
  std::string role;
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, path, "role", role, kError));
  static const char* const kRoles[] = {"primary", "secondary"};
  BODYFIT_RETURN_IF_ERROR(oneOf(role, kRoles, child(path, "role")));
  d.role = role == "primary" ? DimensionRole::kPrimary : DimensionRole::kSecondary;
  d.weight = d.role == DimensionRole::kPrimary ? 3 : 1;
  BODYFIT_RETURN_IF_ERROR(sizing::readNumber(j, path, "weight", d.weight, kError, false));
  if (!(d.weight > 0 && d.weight <= 100))
    return kError.at(child(path, "weight"), formatNumber(d.weight) + " is not in (0, 100]");
  BODYFIT_RETURN_IF_ERROR(
      sizing::readString(j, path, "definition_note", d.definitionNote, kError, false));
  return d;
}

Result<BodyInterval> readInterval(const json& j, const std::string& path, double perUnit) {
  if (!j.is_array() || j.size() != 2)
    return kError.at(path, "must be [low, high] (null for an open end)");
  BodyInterval v;
  for (std::size_t e = 0; e < 2; ++e) {
    if (j[e].is_null()) continue;
    if (!sizing::isFiniteNumber(j[e]))
      return kError.at(path, "ends must be finite numbers or null");
    const double mm = j[e].get<double>() * perUnit;
    if (!(mm > 0 && mm < 5000))
      return kError.at(path, formatNumber(j[e].get<double>()) + " is not a plausible body length");
    (e == 0 ? v.lo : v.hi) = mm;
  }
  if (!v.lo && !v.hi) return kError.at(path, "both ends are open");
  if (v.lo && v.hi && !(*v.lo < *v.hi))
    return kError.at(path, "interval " + intervalText(v, perUnit) + " is reversed");
  return v;
}

Status readSize(const json& j, const std::string& path, const SizeChart& chart, double perUnit,
                double chartStretch, ChartSize& size) {
  if (!j.is_object()) return kError.at(path, "must be an object");
  static const char* const kKeys[] = {"label", "body", "garment", "stretch"};
  BODYFIT_RETURN_IF_ERROR(sizing::onlyKeys(j, path, kKeys, kError));
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, path, "label", size.label, kError));
  if (size.label.empty() || size.label.size() > kMaxLabel)
    return kError.at(child(path, "label"), "must be 1 to 40 characters");
  const std::size_t dims = chart.dimensions.size();
  size.body.assign(dims, BodyInterval{});
  size.garment.assign(dims, std::nullopt);
  auto dimensionOf = [&](const std::string& name) {
    for (std::size_t d = 0; d < dims; ++d)
      if (chart.dimensions[d].measurement == name) return static_cast<int>(d);
    return -1;
  };
  auto body = j.find("body");
  if (body == j.end() || !body->is_object())
    return kError.at(child(path, "body"), "must be an object of intervals");
  for (auto it = body->begin(); it != body->end(); ++it) {
    const std::string where = child(child(path, "body"), it.key());
    const int d = dimensionOf(it.key());
    if (d < 0) return kError.at(where, "not one of the chart's dimensions");
    BODYFIT_ASSIGN_OR_RETURN(size.body[static_cast<std::size_t>(d)],
                             readInterval(*it, where, perUnit));
  }
  const std::string& primary =
      chart.dimensions[static_cast<std::size_t>(chart.primary)].measurement;
  if (!size.body[static_cast<std::size_t>(chart.primary)].lo &&
      !size.body[static_cast<std::size_t>(chart.primary)].hi)
    return kError.at(child(child(path, "body"), primary), "missing (the primary dimension)");
  if (auto garment = j.find("garment"); garment != j.end()) {
    if (!garment->is_object()) return kError.at(child(path, "garment"), "must be an object");
    for (auto it = garment->begin(); it != garment->end(); ++it) {
      const std::string where = child(child(path, "garment"), it.key());
      const int d = dimensionOf(it.key());
      if (d < 0) return kError.at(where, "not one of the chart's dimensions");
      if (!sizing::isFiniteNumber(*it) || !(it->get<double>() * perUnit > 0))
        return kError.at(where, "must be a positive number");
      size.garment[static_cast<std::size_t>(d)] = it->get<double>() * perUnit;
    }
  }
  size.stretch = chartStretch;
  BODYFIT_RETURN_IF_ERROR(sizing::readNumber(j, path, "stretch", size.stretch, kError, false));
  if (!(size.stretch >= 0 && size.stretch <= 1))
    return kError.at(child(path, "stretch"), formatNumber(size.stretch) + " is not in [0, 1]");
  return Status::ok();
}

// Sizes grow: the primary intervals follow each other without overlap, only the first may be
// open below and only the last open above; every other dimension's ends never shrink.
Status checkOrder(const SizeChart& chart, double perUnit) {
  const std::size_t p = static_cast<std::size_t>(chart.primary);
  for (std::size_t s = 0; s < chart.sizes.size(); ++s) {
    const BodyInterval& v = chart.sizes[s].body[p];
    const std::string where = item("sizes", s) + ".body." + chart.dimensions[p].measurement;
    if (!v.lo && s > 0) return kError.at(where, "only the first size may be open below");
    if (!v.hi && s + 1 < chart.sizes.size())
      return kError.at(where, "only the last size may be open above");
  }
  for (std::size_t d = 0; d < chart.dimensions.size(); ++d) {
    const BodyInterval* previous = nullptr;
    std::size_t previousSize = 0;
    for (std::size_t s = 0; s < chart.sizes.size(); ++s) {
      const BodyInterval& v = chart.sizes[s].body[d];
      if (!v.lo && !v.hi) continue;
      const std::string where = item("sizes", s) + ".body." + chart.dimensions[d].measurement;
      if (previous) {
        const std::string other =
            item("sizes", previousSize) + "'s " + intervalText(*previous, perUnit);
        // Primary ends grow strictly, other dimensions' never shrink; an open end must stay
        // open for the sizes after it (open below: only the first; open above: only the last).
        const bool strict = d == p;
        auto shrinks = [strict](const std::optional<double>& now, const std::optional<double>& was,
                                bool openIsLarge) {
          if (now && was) return strict ? *now <= *was : *now < *was;
          if (!now && !was) return false;
          return openIsLarge ? !was.has_value() : !now.has_value();
        };
        if (shrinks(v.lo, previous->lo, false) || shrinks(v.hi, previous->hi, true))
          return kError.at(where, "interval " + intervalText(v, perUnit) + " does not grow from " +
                                      other + " (sizes must grow)");
        if (d == p && v.lo && previous->hi && *v.lo < *previous->hi)
          return kError.at(where, "interval " + intervalText(v, perUnit) + " overlaps " + other);
      }
      previous = &v;
      previousSize = s;
    }
  }
  return Status::ok();
}

}  // namespace

Result<SizeChart> parseSizeChart(const std::string& text, const SizingModel& model) {
  if (text.size() > (1u << 20)) return kError.at("", "larger than 1 MB");
  BODYFIT_ASSIGN_OR_RETURN(const json j, sizing::parseJson(text, kError));
  static const char* const kKeys[] = {"format",      "name",       "garment", "sex",
                                      "size_system", "size_group", "unit",    "stretch",
                                      "dimensions",  "sizes",      "source"};
  BODYFIT_RETURN_IF_ERROR(sizing::onlyKeys(j, "", kKeys, kError));
  SizeChart chart;
  std::string format;
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "format", format, kError));
  if (format != kFormat) return kError.at("format", "'" + format + "' is not " + kFormat);
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "name", chart.name, kError, false));
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "garment", chart.garment, kError));
  if (chart.garment.empty()) return kError.at("garment", "must not be empty");
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "sex", chart.sex, kError));
  BODYFIT_RETURN_IF_ERROR(oneOf(chart.sex, kSexes, "sex"));
  BODYFIT_RETURN_IF_ERROR(
      sizing::readString(j, "", "size_system", chart.sizeSystem, kError, false));
  chart.sizeGroup = "regular";
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "size_group", chart.sizeGroup, kError, false));
  BODYFIT_RETURN_IF_ERROR(oneOf(chart.sizeGroup, kGroups, "size_group"));
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "unit", chart.sourceUnit, kError));
  double perUnit = 0;
  for (const Unit& u : kUnits)
    if (chart.sourceUnit == u.name) perUnit = u.mm;
  if (perUnit == 0) return kError.at("unit", "'" + chart.sourceUnit + "' is not one of mm, cm, in");
  if (auto source = j.find("source"); source != j.end() && !source->is_string())
    return kError.at("source", "must be a string");
  double stretch = 0;
  BODYFIT_RETURN_IF_ERROR(sizing::readNumber(j, "", "stretch", stretch, kError, false));
  if (!(stretch >= 0 && stretch <= 1))
    return kError.at("stretch", formatNumber(stretch) + " is not in [0, 1]");

  auto dims = j.find("dimensions");
  if (dims == j.end() || !dims->is_array()) return kError.at("dimensions", "must be an array");
  if (dims->empty() || dims->size() > kMaxDimensions)
    return kError.at("dimensions", "must hold 1 to 16 dimensions");
  chart.primary = -1;
  for (std::size_t i = 0; i < dims->size(); ++i) {
    BODYFIT_ASSIGN_OR_RETURN(ChartDimension d,
                             readDimension((*dims)[i], item("dimensions", i), model));
    for (std::size_t k = 0; k < chart.dimensions.size(); ++k)
      if (chart.dimensions[k].measurement == d.measurement)
        return kError.at(item("dimensions", i) + ".measurement",
                         "'" + d.measurement + "' repeats dimensions[" + std::to_string(k) + "]");
    if (d.role == DimensionRole::kPrimary) {
      if (chart.primary >= 0)
        return kError.at(item("dimensions", i) + ".role",
                         "a second primary (dimensions[" + std::to_string(chart.primary) +
                             "] is the primary; a chart has exactly one)");
      chart.primary = static_cast<int>(i);
    }
    chart.dimensions.push_back(std::move(d));
  }
  if (chart.primary < 0) return kError.at("dimensions", "no primary dimension");

  auto sizes = j.find("sizes");
  if (sizes == j.end() || !sizes->is_array()) return kError.at("sizes", "must be an array");
  if (sizes->empty()) return kError.at("sizes", "is empty");
  if (sizes->size() > kMaxSizes) return kError.at("sizes", "holds more than 64 sizes");
  for (std::size_t s = 0; s < sizes->size(); ++s) {
    ChartSize size;
    BODYFIT_RETURN_IF_ERROR(readSize((*sizes)[s], item("sizes", s), chart, perUnit, stretch, size));
    for (std::size_t k = 0; k < chart.sizes.size(); ++k)
      if (chart.sizes[k].label == size.label)
        return kError.at(item("sizes", s) + ".label",
                         "'" + size.label + "' repeats sizes[" + std::to_string(k) + "]");
    chart.sizes.push_back(std::move(size));
  }
  BODYFIT_RETURN_IF_ERROR(checkOrder(chart, perUnit));
  return chart;
}

}  // namespace bodyfit
