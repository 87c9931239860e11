// The ANSUR II statistics the population is drawn from, and the population compared with them
// (population.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "population/population.h"

namespace bodyfit::population {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using nlohmann::json;

int AnsurStats::indexOf(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

Result<AnsurStats> parseAnsurStats(const std::string& jsonText, const std::string& sex) {
  auto bad = [](const std::string& what) {
    return Status(ErrorCode::kModelFormat, "ANSUR statistics: " + what);
  };
  const json doc = json::parse(jsonText, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object()) return bad("not JSON");
  if (!doc.contains("variables") || !doc["variables"].is_array()) return bad("no 'variables'");
  if (!doc.contains("sexes") || !doc["sexes"].is_object()) return bad("no 'sexes'");
  if (!doc["sexes"].contains(sex))
    return Status(ErrorCode::kInvalidArgument, "ANSUR statistics have no sex '" + sex + "'");
  AnsurStats stats;
  stats.sex = sex;
  if (doc.contains("attribution") && doc["attribution"].is_string())
    stats.attribution = doc["attribution"].get<std::string>();
  for (const json& v : doc["variables"]) {
    if (!v.is_object() || !v.contains("name") || !v["name"].is_string())
      return bad("a variable without a name");
    stats.names.push_back(v["name"].get<std::string>());
  }
  const json& s = doc["sexes"][sex];
  const auto n = static_cast<Eigen::Index>(stats.names.size());
  stats.mean.resize(n);
  stats.sd.resize(n);
  if (!s.contains("measurements") || !s["measurements"].is_object())
    return bad(sex + " has no 'measurements'");
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::string& name = stats.names[i];
    const json& m = s["measurements"].contains(name) ? s["measurements"][name] : json();
    if (!m.is_object() || !m.contains("mean") || !m["mean"].is_number() || !m.contains("sd") ||
        !m["sd"].is_number())
      return bad(sex + " lacks mean / sd of '" + name + "'");
    stats.mean[i] = m["mean"].get<double>();
    stats.sd[i] = m["sd"].get<double>();
  }
  auto matrix = [&](const char* key, MatrixXd& out) -> Status {
    if (!s.contains(key) || !s[key].is_array() || s[key].size() != stats.names.size())
      return bad(sex + " '" + key + "' is not a " + std::to_string(n) + "-row matrix");
    out.resize(n, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const json& row = s[key][i];
      if (!row.is_array() || row.size() != stats.names.size())
        return bad(sex + " '" + key + "' row " + std::to_string(i) + " has the wrong length");
      for (Eigen::Index j = 0; j < n; ++j) {
        if (!row[j].is_number()) return bad(sex + " '" + key + "' has a non-number");
        out(i, j) = row[j].get<double>();
      }
    }
    return Status::ok();
  };
  BODYFIT_RETURN_IF_ERROR(matrix("covariance", stats.covariance));
  BODYFIT_RETURN_IF_ERROR(matrix("correlation", stats.correlation));
  return stats;
}

bool Comparison::withinTargets() const {
  return worstMeanOffsetSd <= 0.1 && worstSdRatioError <= 0.1 && worstCorrelation <= 0.1;
}

Comparison compare(const Population& p, const AnsurStats& stats, bool targets) {
  Comparison out;
  const std::size_t m = p.measurementNames.size();
  const std::size_t k = p.bodies.size();
  MatrixXd x(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(m));
  for (std::size_t b = 0; b < k; ++b)
    for (std::size_t i = 0; i < m; ++i)
      x(b, i) = targets ? p.bodies[b].target[i] : p.bodies[b].achieved[i];
  const VectorXd mean = x.colwise().mean();
  const MatrixXd centred = x.rowwise() - mean.transpose();
  const MatrixXd cov = centred.transpose() * centred / std::max<double>(1.0, k - 1.0);
  const VectorXd sd = cov.diagonal().cwiseSqrt();
  std::vector<int> s(m);
  for (std::size_t i = 0; i < m; ++i) s[i] = stats.indexOf(p.measurementNames[i]);
  for (std::size_t i = 0; i < m; ++i) {
    ComparisonRow row;
    row.name = p.measurementNames[i];
    const auto ii = static_cast<Eigen::Index>(i);
    row.ansurMean = stats.mean[s[i]];
    row.ansurSd = stats.sd[s[i]];
    row.mean = mean[ii];
    row.sd = sd[ii];
    row.meanOffsetSd = (row.mean - row.ansurMean) / row.ansurSd;
    row.sdRatio = row.sd / row.ansurSd;
    for (std::size_t j = 0; j < m; ++j) {
      if (j == i) continue;
      const auto jj = static_cast<Eigen::Index>(j);
      const double r = cov(ii, jj) / (sd[ii] * sd[jj]);
      const double d = std::abs(r - stats.correlation(s[i], s[j]));
      if (d > row.worstCorrelation)
        row.worstCorrelation = d, row.worstPartner = p.measurementNames[j];
    }
    out.worstMeanOffsetSd = std::max(out.worstMeanOffsetSd, std::abs(row.meanOffsetSd));
    out.worstSdRatioError = std::max(out.worstSdRatioError, std::abs(row.sdRatio - 1));
    if (row.worstCorrelation > out.worstCorrelation) {
      out.worstCorrelation = row.worstCorrelation;
      out.worstPair = row.name + " / " + row.worstPartner;
    }
    out.rows.push_back(row);
  }
  return out;
}

std::string formatComparison(const Comparison& c) {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof line, "%-24s %9s %8s %9s %8s %8s %7s  %-6s %s\n", "measurement",
                "ANSUR", "SD", "pop", "SD", "offset", "SD", "|dr|", "worst partner");
  out << line;
  std::snprintf(line, sizeof line, "%-24s %9s %8s %9s %8s %8s %7s\n", "", "mean", "", "mean", "",
                "(SD)", "ratio");
  out << line;
  for (const ComparisonRow& r : c.rows) {
    std::snprintf(line, sizeof line, "%-24s %9.2f %8.2f %9.2f %8.2f %+8.3f %7.3f  %6.3f %s\n",
                  r.name.c_str(), r.ansurMean, r.ansurSd, r.mean, r.sd, r.meanOffsetSd, r.sdRatio,
                  r.worstCorrelation, r.worstPartner.c_str());
    out << line;
  }
  std::snprintf(line, sizeof line,
                "worst: mean offset %.3f SD (target 0.1), SD ratio error %.1f %% (10 %%), "
                "correlation %.3f (0.1) %s: %s\n",
                c.worstMeanOffsetSd, 100 * c.worstSdRatioError, c.worstCorrelation,
                c.worstPair.c_str(), c.withinTargets() ? "within targets" : "OUTSIDE targets");
  out << line;
  return out.str();
}

}  // namespace bodyfit::population
