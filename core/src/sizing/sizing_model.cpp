// The `bodyfit-sizing/1` file: the population Gaussian a recommendation needs, read defensively
// (it arrives over the network) and written deterministically (the committed files are what the
// tool writes).
#include <Eigen/Cholesky>
#include <cmath>

#include "bodyfit/sizing.h"
#include "sizing/json_fields.h"

namespace bodyfit {
namespace {

using sizing::child;
using sizing::FieldError;
using sizing::item;
using sizing::json;
using ordered_json = nlohmann::ordered_json;

constexpr const char* kFormat = "bodyfit-sizing/1";
const FieldError kError(ErrorCode::kModelFormat);

Status checkMeasurement(const SizingMeasurement& m, const std::string& path) {
  if (m.name.empty()) return kError.at(child(path, "name"), "must be a non-empty string");
  if (m.unit != "mm" && m.unit != "kg") return kError.at(child(path, "unit"), "must be mm or kg");
  if (!(m.min < m.max) || !std::isfinite(m.min) || !std::isfinite(m.max))
    return kError.at(path, "plausible range [" + sizing::formatNumber(m.min) + ", " +
                               sizing::formatNumber(m.max) + "] is empty or reversed");
  if (!(m.entrySd >= 0) || !std::isfinite(m.entrySd))
    return kError.at(child(path, "entry_sd"), "must be a finite number ≥ 0");
  return Status::ok();
}

Status checkGaussian(const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov, std::size_t m) {
  const auto n = static_cast<Eigen::Index>(m);
  if (mean.size() != n) return kError.at("mean", "must hold one value per measurement");
  if (cov.rows() != n || cov.cols() != n)
    return kError.at("covariance", "must be a square matrix of the measurements' size");
  if (!mean.allFinite()) return kError.at("mean", "must hold finite numbers");
  if (!cov.allFinite()) return kError.at("covariance", "must hold finite numbers");
  if (!cov.isApprox(cov.transpose(), 1e-9)) return kError.at("covariance", "is not symmetric");
  if (Eigen::LLT<Eigen::MatrixXd>(cov).info() != Eigen::Success)
    return kError.at("covariance", "is not positive definite");
  return Status::ok();
}

Result<SizingMeasurement> readMeasurement(const json& j, const std::string& path) {
  if (!j.is_object()) return kError.at(path, "must be an object");
  static const char* const kKeys[] = {"name", "unit",     "description", "min",
                                      "max",  "entry_sd", "askable"};
  BODYFIT_RETURN_IF_ERROR(sizing::onlyKeys(j, path, kKeys, kError));
  SizingMeasurement m;
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, path, "name", m.name, kError));
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, path, "unit", m.unit, kError));
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, path, "description", m.description, kError, false));
  BODYFIT_RETURN_IF_ERROR(sizing::readNumber(j, path, "min", m.min, kError));
  BODYFIT_RETURN_IF_ERROR(sizing::readNumber(j, path, "max", m.max, kError));
  BODYFIT_RETURN_IF_ERROR(sizing::readNumber(j, path, "entry_sd", m.entrySd, kError));
  auto askable = j.find("askable");
  if (askable != j.end()) {
    if (!askable->is_boolean()) return kError.at(child(path, "askable"), "must be true or false");
    m.askable = askable->get<bool>();
  }
  return m;
}

Result<Eigen::VectorXd> readVector(const json& j, const std::string& path) {
  if (!j.is_array()) return kError.at(path, "must be an array of numbers");
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!sizing::isFiniteNumber(j[i])) return kError.at(item(path, i), "must be a finite number");
    v[static_cast<Eigen::Index>(i)] = j[i].get<double>();
  }
  return v;
}

}  // namespace

Result<SizingModel> SizingModel::fromParts(std::string sex,
                                           std::vector<SizingMeasurement> measurements,
                                           Eigen::VectorXd mean, Eigen::MatrixXd covariance,
                                           std::string provenanceJson) {
  if (sex != "female" && sex != "male") return kError.at("sex", "must be female or male");
  if (measurements.empty()) return kError.at("measurements", "must not be empty");
  for (std::size_t i = 0; i < measurements.size(); ++i) {
    BODYFIT_RETURN_IF_ERROR(checkMeasurement(measurements[i], item("measurements", i)));
    for (std::size_t k = 0; k < i; ++k)
      if (measurements[k].name == measurements[i].name)
        return kError.at(
            item("measurements", i) + ".name",
            "'" + measurements[i].name + "' repeats measurements[" + std::to_string(k) + "]");
  }
  BODYFIT_RETURN_IF_ERROR(checkGaussian(mean, covariance, measurements.size()));
  const json provenance = json::parse(provenanceJson, nullptr, false);
  if (provenance.is_discarded() || !provenance.is_object())
    return kError.at("provenance", "must be a JSON object");
  SizingModel model;
  model.sex_ = std::move(sex);
  model.measurements_ = std::move(measurements);
  model.mean_ = std::move(mean);
  model.covariance_ = std::move(covariance);
  model.provenanceJson_ = provenance.dump();
  return model;
}

Result<SizingModel> SizingModel::fromJson(const std::string& text) {
  BODYFIT_ASSIGN_OR_RETURN(const json j, sizing::parseJson(text, kError));
  static const char* const kKeys[] = {"format", "sex",        "measurements",
                                      "mean",   "covariance", "provenance"};
  BODYFIT_RETURN_IF_ERROR(sizing::onlyKeys(j, "", kKeys, kError));
  std::string format, sex;
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "format", format, kError));
  if (format != kFormat)
    return kError.at("format", "'" + format + "' is not " + std::string(kFormat));
  BODYFIT_RETURN_IF_ERROR(sizing::readString(j, "", "sex", sex, kError));
  auto list = j.find("measurements");
  if (list == j.end() || !list->is_array()) return kError.at("measurements", "must be an array");
  std::vector<SizingMeasurement> measurements;
  for (std::size_t i = 0; i < list->size(); ++i) {
    BODYFIT_ASSIGN_OR_RETURN(SizingMeasurement m,
                             readMeasurement((*list)[i], item("measurements", i)));
    measurements.push_back(std::move(m));
  }
  auto meanField = j.find("mean");
  if (meanField == j.end()) return kError.at("mean", "missing");
  BODYFIT_ASSIGN_OR_RETURN(Eigen::VectorXd mean, readVector(*meanField, "mean"));
  auto covField = j.find("covariance");
  if (covField == j.end() || !covField->is_array())
    return kError.at("covariance", "must be an array of rows");
  const auto n = static_cast<Eigen::Index>(measurements.size());
  if (static_cast<Eigen::Index>(covField->size()) != n)
    return kError.at("covariance", "must have one row per measurement");
  Eigen::MatrixXd cov(n, n);
  for (Eigen::Index r = 0; r < n; ++r) {
    BODYFIT_ASSIGN_OR_RETURN(Eigen::VectorXd row,
                             readVector((*covField)[static_cast<std::size_t>(r)],
                                        item("covariance", static_cast<std::size_t>(r))));
    if (row.size() != n)
      return kError.at(item("covariance", static_cast<std::size_t>(r)),
                       "must have one value per measurement");
    cov.row(r) = row.transpose();
  }
  std::string provenance = "{}";
  if (auto p = j.find("provenance"); p != j.end()) {
    if (!p->is_object()) return kError.at("provenance", "must be an object");
    provenance = p->dump();
  }
  return fromParts(std::move(sex), std::move(measurements), std::move(mean), std::move(cov),
                   std::move(provenance));
}

std::string SizingModel::toJson() const {
  ordered_json j;
  j["format"] = kFormat;
  j["sex"] = sex_;
  j["provenance"] = ordered_json::parse(provenanceJson_);
  ordered_json list = ordered_json::array();
  for (const SizingMeasurement& m : measurements_) {
    ordered_json e;
    e["name"] = m.name;
    e["unit"] = m.unit;
    e["description"] = m.description;
    e["min"] = m.min;
    e["max"] = m.max;
    e["entry_sd"] = m.entrySd;
    e["askable"] = m.askable;
    list.push_back(std::move(e));
  }
  j["measurements"] = std::move(list);
  j["mean"] = std::vector<double>(mean_.data(), mean_.data() + mean_.size());
  ordered_json rows = ordered_json::array();
  for (Eigen::Index r = 0; r < covariance_.rows(); ++r) {
    const Eigen::VectorXd row = covariance_.row(r).transpose();
    rows.push_back(std::vector<double>(row.data(), row.data() + row.size()));
  }
  j["covariance"] = std::move(rows);
  return j.dump(1) + "\n";
}

int SizingModel::index(const std::string& name) const {
  for (std::size_t i = 0; i < measurements_.size(); ++i)
    if (measurements_[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace bodyfit
