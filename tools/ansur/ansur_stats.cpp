#include "ansur/ansur_stats.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "io/file_io.h"

namespace bodyfit::ansur {
namespace {

std::string lowerAscii(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

std::string fileName(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

Status csvError(const std::string& sourceName, std::size_t line, const std::string& what) {
  return Status(ErrorCode::kModelFormat,
                sourceName + ": line " + std::to_string(line) + ": " + what);
}

// A cell as a non-negative finite number; nullopt when it is not one.
std::optional<double> parseNumber(const std::string& cell) {
  std::size_t begin = 0, end = cell.size();
  while (begin < end && (cell[begin] == ' ' || cell[begin] == '\t')) ++begin;
  while (end > begin && (cell[end - 1] == ' ' || cell[end - 1] == '\t')) --end;
  if (begin == end) return std::nullopt;
  const std::string text = cell.substr(begin, end - begin);
  char* stop = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &stop);
  if (stop != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(value) || value < 0)
    return std::nullopt;
  return value;
}

// Linear interpolation between order statistics at position (n - 1) p (numpy's default).
double percentile(const std::vector<double>& sorted, double p) {
  const double position = p * static_cast<double>(sorted.size() - 1);
  const std::size_t lower = static_cast<std::size_t>(std::floor(position));
  const std::size_t upper = std::min(lower + 1, sorted.size() - 1);
  const double t = position - static_cast<double>(lower);
  return sorted[lower] + t * (sorted[upper] - sorted[lower]);
}

std::string ansurExpression(const Variable& v) {
  std::string text = v.column;
  if (v.scale != 1.0) {
    char divisor[32];
    std::snprintf(divisor, sizeof divisor, "%g", 1.0 / v.scale);
    text += std::string(" / ") + divisor;
  }
  return text;
}

// nlohmann prints one array element per line; a 24 x 24 matrix reads (and diffs) better with one
// row per line, so arrays holding only numbers are joined onto one line. Strings are skipped over
// so that brackets inside them are left alone.
std::string joinNumberArrays(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool inString = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) {
        out += text[++i];
      } else if (c == '"') {
        inString = false;
      }
      continue;
    }
    if (c == '"') inString = true;
    if (c != '[') {
      out += c;
      continue;
    }
    const std::size_t close = text.find(']', i);
    const std::string inside = text.substr(i + 1, close - i - 1);
    const bool numbersOnly = close != std::string::npos &&
                             inside.find_first_not_of("0123456789+-.eE, \n") == std::string::npos;
    if (!numbersOnly) {
      out += c;
      continue;
    }
    std::string joined = "[";
    std::string token;
    for (char d : inside + ",") {
      if (d == ',') {
        if (!token.empty()) joined += (joined.size() > 1 ? ", " : "") + token;
        token.clear();
      } else if (d != ' ' && d != '\n') {
        token += d;
      }
    }
    out += joined + "]";
    i = close;
  }
  return out;
}

}  // namespace

Result<CsvTable> parseCsv(const std::string& text, const std::string& sourceName) {
  CsvTable table;
  std::vector<std::string> record;
  std::string field;
  bool quoted = false;       // inside a quoted field
  bool fieldQuoted = false;  // the current field was quoted (text may not follow its close)
  bool recordEmpty = true;   // nothing at all on this record yet (blank lines are skipped)
  std::size_t line = 1, recordLine = 1, quoteLine = 1;
  std::size_t i = 0;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) i = 3;

  auto endRecord = [&]() -> Status {
    if (recordEmpty) return Status::ok();
    record.push_back(std::move(field));
    field.clear();
    fieldQuoted = false;
    recordEmpty = true;
    if (table.header.empty()) {
      table.header = std::move(record);
    } else if (record.size() != table.header.size()) {
      return csvError(sourceName, recordLine,
                      "row has " + std::to_string(record.size()) + " fields, the header has " +
                          std::to_string(table.header.size()));
    } else {
      table.rows.push_back(std::move(record));
      table.rowLines.push_back(recordLine);
    }
    record.clear();
    return Status::ok();
  };

  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') continue;  // CRLF: LF ends it
    if (c == '\n') {
      BODYFIT_RETURN_IF_ERROR(endRecord());
      ++line;
      recordLine = line;
      continue;
    }
    if (recordEmpty) recordLine = line;
    recordEmpty = false;
    if (c == ',') {
      record.push_back(std::move(field));
      field.clear();
      fieldQuoted = false;
    } else if (fieldQuoted) {
      return csvError(sourceName, line, "text after the closing quote of a field");
    } else if (c == '"' && field.empty()) {
      quoted = true;
      fieldQuoted = true;
      quoteLine = line;
    } else {
      field += c;
    }
  }
  if (quoted) return csvError(sourceName, quoteLine, "a quoted field is never closed");
  BODYFIT_RETURN_IF_ERROR(endRecord());
  if (table.header.empty())
    return Status(ErrorCode::kModelFormat, sourceName + ": empty file, no header");
  return table;
}

Result<AnsurSample> readAnsur(const std::string& csvPath) {
  BODYFIT_ASSIGN_OR_RETURN(const std::string text, io::readTextFile(csvPath));
  BODYFIT_ASSIGN_OR_RETURN(const CsvTable table, parseCsv(text, csvPath));

  std::multimap<std::string, std::size_t> columnIndex;
  for (std::size_t c = 0; c < table.header.size(); ++c)
    columnIndex.emplace(lowerAscii(table.header[c]), c);
  auto findColumn = [&](const char* name, const char* variable) -> Result<std::size_t> {
    const std::string key = lowerAscii(name);
    const std::size_t count = columnIndex.count(key);
    if (count == 1) return columnIndex.find(key)->second;
    return Status(ErrorCode::kModelFormat,
                  csvPath + ": " + (count == 0 ? "no column '" : "more than one column '") + name +
                      "' (needed for " + variable + ")");
  };
  std::vector<std::size_t> sources;
  for (const Variable& v : kVariables) {
    BODYFIT_ASSIGN_OR_RETURN(const std::size_t column, findColumn(v.column, v.name));
    sources.push_back(column);
  }

  AnsurSample sample;
  sample.path = csvPath;
  sample.rowCount = table.rows.size();
  sample.values.reserve(table.rows.size());
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const std::vector<std::string>& row = table.rows[r];
    auto cell = [&](std::size_t column) -> Result<double> {
      const std::optional<double> value = parseNumber(row[column]);
      if (value) return *value;
      return Status(ErrorCode::kModelFormat, csvPath + ": row " + std::to_string(r + 1) +
                                                 " (line " + std::to_string(table.rowLines[r]) +
                                                 "), column '" + table.header[column] + "': '" +
                                                 row[column] + "' is not a non-negative number");
    };
    std::vector<std::optional<double>> values(kVariables.size());
    for (std::size_t j = 0; j < kVariables.size(); ++j) {
      BODYFIT_ASSIGN_OR_RETURN(const double a, cell(sources[j]));
      if (a == 0) continue;  // the survey's "not measured"
      values[j] = a * kVariables[j].scale;
    }
    sample.values.push_back(std::move(values));
  }
  return sample;
}

Result<SexStatistics> computeStatistics(const AnsurSample& sample, const std::string& sex) {
  const std::size_t m = kVariables.size();
  SexStatistics stats;
  stats.sex = sex;
  stats.sourceFile = fileName(sample.path);
  stats.rowCount = sample.rowCount;

  for (std::size_t j = 0; j < m; ++j) {
    std::vector<double> x;
    for (const auto& subject : sample.values)
      if (subject[j]) x.push_back(*subject[j]);
    if (x.size() < 2)
      return Status(ErrorCode::kModelFormat, sample.path + ": " + kVariables[j].name + " has " +
                                                 std::to_string(x.size()) +
                                                 " values, statistics need at least 2");
    VariableSummary s;
    s.n = x.size();
    double sum = 0;
    for (double v : x) sum += v;
    s.mean = sum / static_cast<double>(s.n);
    double squares = 0;  // two passes: no cancellation from sum(x^2) - n mean^2
    for (double v : x) squares += (v - s.mean) * (v - s.mean);
    s.sd = std::sqrt(squares / static_cast<double>(s.n - 1));
    std::sort(x.begin(), x.end());
    s.min = x.front();
    s.max = x.back();
    s.p01 = percentile(x, 0.01);
    s.p99 = percentile(x, 0.99);
    stats.variables.push_back(s);
  }

  std::vector<const std::vector<std::optional<double>>*> complete;
  for (const auto& subject : sample.values)
    if (std::all_of(subject.begin(), subject.end(), [](const auto& v) { return v.has_value(); }))
      complete.push_back(&subject);
  stats.completeCases = complete.size();
  if (complete.size() < 2)
    return Status(ErrorCode::kModelFormat,
                  sample.path + ": " + std::to_string(complete.size()) +
                      " subjects have every measurement, covariances need at least 2");
  std::vector<double> mean(m, 0.0);
  for (const auto* subject : complete)
    for (std::size_t j = 0; j < m; ++j) mean[j] += *(*subject)[j];
  for (double& v : mean) v /= static_cast<double>(complete.size());
  stats.covariance.assign(m, std::vector<double>(m, 0.0));
  for (const auto* subject : complete)
    for (std::size_t a = 0; a < m; ++a)
      for (std::size_t b = a; b < m; ++b)
        stats.covariance[a][b] += (*(*subject)[a] - mean[a]) * (*(*subject)[b] - mean[b]);
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = a; b < m; ++b) {
      stats.covariance[a][b] /= static_cast<double>(complete.size() - 1);
      stats.covariance[b][a] = stats.covariance[a][b];
    }
  for (std::size_t j = 0; j < m; ++j)
    if (!(stats.covariance[j][j] > 0))
      return Status(ErrorCode::kModelFormat, sample.path + ": " + kVariables[j].name +
                                                 " is constant over the complete cases, its "
                                                 "correlations are undefined");
  stats.correlation.assign(m, std::vector<double>(m, 1.0));
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = 0; b < m; ++b)
      if (a != b)
        stats.correlation[a][b] = std::clamp(
            stats.covariance[a][b] / std::sqrt(stats.covariance[a][a] * stats.covariance[b][b]),
            -1.0, 1.0);
  return stats;
}

Result<std::vector<SexStatistics>> computeFolderStatistics(const std::string& folder) {
  std::vector<SexStatistics> sexes;
  for (const SourceFile& source : kSourceFiles) {
    const std::string path = (std::filesystem::path(folder) / source.fileName).string();
    BODYFIT_ASSIGN_OR_RETURN(const AnsurSample sample, readAnsur(path));
    BODYFIT_ASSIGN_OR_RETURN(SexStatistics stats, computeStatistics(sample, source.sex));
    sexes.push_back(std::move(stats));
  }
  return sexes;
}

double roundSignificant(double value) {
  if (value == 0 || !std::isfinite(value)) return value == 0 ? 0.0 : value;
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  const double rounded = std::strtod(text, nullptr);
  return rounded == 0 ? 0.0 : rounded;
}

std::string toJson(const std::vector<SexStatistics>& sexes) {
  using Json = nlohmann::ordered_json;
  Json root;
  root["format"] = "bodyfit-ansur2-stats";
  root["version"] = 1;
  root["attribution"] = kAttribution;
  Json sources = Json::array();
  for (const SexStatistics& s : sexes)
    sources.push_back({{"sex", s.sex}, {"file", s.sourceFile}, {"rows", s.rowCount}});
  root["sources"] = sources;
  root["regenerate"] = kRegenerateCommand;
  root["units"] = {{"length", "mm"}, {"mass", "kg"}, {"age", "years"}};
  root["method"] = {
      {"missing_values",
       "A 0 cell is ANSUR's 'not measured'. A subject is left out of the statistics of a variable "
       "it lacks (crotch_length is missing when either part is); n, mean, sd, min, max, p01 and "
       "p99 use every subject that has the variable."},
      {"covariance",
       "Covariance and correlation use complete cases only (subjects with every variable, "
       "complete_cases), so each matrix is one consistent sample and positive semidefinite; "
       "pairwise-complete estimates can be indefinite. Rows and columns follow 'variables'."},
      {"estimators",
       "sd and covariance divide by n - 1; p01 and p99 interpolate linearly between order "
       "statistics at position (n - 1) p."},
      {"precision", "every number is rounded to 6 significant digits"},
  };
  Json variables = Json::array();
  for (const Variable& v : kVariables)
    variables.push_back({{"name", v.name}, {"ansur", ansurExpression(v)}, {"unit", v.unit}});
  root["variables"] = variables;
  Json omitted = Json::array();
  for (const Omitted& o : kOmitted) omitted.push_back({{"name", o.name}, {"reason", o.reason}});
  root["omitted"] = omitted;

  auto matrix = [](const std::vector<std::vector<double>>& rows) {
    Json out = Json::array();
    for (const auto& row : rows) {
      Json line = Json::array();
      for (double v : row) line.push_back(roundSignificant(v));
      out.push_back(line);
    }
    return out;
  };
  Json bySex = Json::object();
  for (const SexStatistics& s : sexes) {
    Json entry;
    entry["file"] = s.sourceFile;
    entry["rows"] = s.rowCount;
    entry["complete_cases"] = s.completeCases;
    Json measurements = Json::object();
    for (std::size_t j = 0; j < s.variables.size(); ++j) {
      const VariableSummary& v = s.variables[j];
      measurements[kVariables[j].name] = {
          {"n", v.n},
          {"mean", roundSignificant(v.mean)},
          {"sd", roundSignificant(v.sd)},
          {"min", roundSignificant(v.min)},
          {"p01", roundSignificant(v.p01)},
          {"p99", roundSignificant(v.p99)},
          {"max", roundSignificant(v.max)},
      };
    }
    entry["measurements"] = measurements;
    entry["covariance"] = matrix(s.covariance);
    entry["correlation"] = matrix(s.correlation);
    bySex[s.sex] = entry;
  }
  root["sexes"] = bySex;
  return joinNumberArrays(root.dump(2)) + "\n";
}

}  // namespace bodyfit::ansur
