// Per-sex statistics of the catalogue measurements in ANSUR II (the 2012 Anthropometric Survey of
// U.S. Army Personnel; Gordon et al. 2014, NATICK/TR-15/007; US Government work, public domain).
//
// Reads the two public CSVs (data/ansur2/README.md: latin-1, millimetres, `weightkg` in
// tenths of a kilogram, 0 = not measured) and computes, per sex, the mean, SD, min, max, 1st/99th
// percentiles, covariance and correlation of every catalogue measurement ANSUR has
// (docs/measurements.md §1), plus body mass and age. The statistics are committed as
// data/ansur2_stats.json; the CSVs are committed too, so a clone regenerates them.
//
// Missing values (a 0 cell, the survey's "not measured"):
// - a subject is dropped from the statistics of a measurement whose value is missing; the
//   per-measurement n, mean, sd, min, max and percentiles use every subject that has it;
// - covariance and correlation use complete cases only (subjects with all variables present), so
//   the matrices are one consistent sample: positive semidefinite and usable for a Cholesky
//   factor when sampling a population. Pairwise-complete estimates keep more data but can give an
//   indefinite matrix. In the public ANSUR II files none of these columns has a 0, so the complete
//   cases are all subjects and both choices agree there.
// Statistics: SD and covariance divide by n - 1; percentiles interpolate linearly between order
// statistics (position (n - 1) p, numpy's default / R type 7).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "bodyfit/status.h"

namespace bodyfit::ansur {

// One output variable: a bodyfit measurement name and how it comes from ANSUR columns.
struct Variable {
  const char* name;    // bodyfit name (docs/measurements.md), or "age"
  const char* column;  // ANSUR II column
  double scale;        // value = column * scale
  const char* unit;    // "mm", "kg" or "years"
};

// THE mapping table: the catalogue measurements in docs/measurements.md §1 order (those ANSUR has),
// then age. Column names match the CSV header case-insensitively (the files disagree on case).
inline constexpr std::array<Variable, 24> kVariables = {{
    {"stature", "stature", 1.0, "mm"},
    {"cervicale_height", "cervicaleheight", 1.0, "mm"},
    {"waist_height", "waistheightomphalion", 1.0, "mm"},
    {"crotch_height", "crotchheight", 1.0, "mm"},
    {"knee_height", "kneeheightmidpatella", 1.0, "mm"},
    {"shoulder_breadth", "biacromialbreadth", 1.0, "mm"},
    {"hip_breadth", "hipbreadth", 1.0, "mm"},
    {"upper_arm_length", "acromionradialelength", 1.0, "mm"},
    {"forearm_length", "radialestylionlength", 1.0, "mm"},
    {"arm_length", "sleeveoutseam", 1.0, "mm"},
    {"back_waist_length", "waistbacklength", 1.0, "mm"},
    // crotchlengthomphalion already runs from the front omphalion through the crotch to the back
    // omphalion level (female mean 621 mm); crotchlengthposterioromphalion (342 mm) is its back
    // part, so the sum of the two (a first catalogue's rule) counts the back twice (963 mm, against
    // 574-607 mm for the same path on the default bodies). Decided by measurement: the front column
    // alone.
    {"crotch_length", "crotchlengthomphalion", 1.0, "mm"},
    {"head_circumference", "headcircumference", 1.0, "mm"},
    {"neck_circumference", "neckcircumference", 1.0, "mm"},
    {"shoulder_circumference", "shouldercircumference", 1.0, "mm"},
    {"chest_circumference", "chestcircumference", 1.0, "mm"},
    {"waist_circumference", "waistcircumference", 1.0, "mm"},
    {"hip_circumference", "buttockcircumference", 1.0, "mm"},
    {"thigh_circumference", "thighcircumference", 1.0, "mm"},
    {"calf_circumference", "calfcircumference", 1.0, "mm"},
    {"ankle_circumference", "anklecircumference", 1.0, "mm"},
    // upper_arm_circumference sits here in the catalogue: see kOmitted.
    {"wrist_circumference", "wristcircumference", 1.0, "mm"},
    {"body_mass", "weightkg", 0.1, "kg"},  // weightkg is in tenths of a kilogram
    {"age", "Age", 1.0, "years"},
}};

// Catalogue measurements with no ANSUR II column, and why.
struct Omitted {
  const char* name;
  const char* reason;
};
inline constexpr std::array<Omitted, 1> kOmitted = {{
    {"upper_arm_circumference",
     "no ANSUR II column: ANSUR's bicepscircumferenceflexed is taken flexed, the catalogue's girth "
     "relaxed, so they are not comparable"},
}};

// The two public files and the sex each holds, in output order.
struct SourceFile {
  const char* sex;
  const char* fileName;
};
inline constexpr std::array<SourceFile, 2> kSourceFiles = {{
    {"female", "ANSUR_II_FEMALE_Public.csv"},
    {"male", "ANSUR_II_MALE_Public.csv"},
}};

inline constexpr const char* kAttribution =
    "ANSUR II (2012 Anthropometric Survey of U.S. Army Personnel), Gordon et al. 2014, "
    "NATICK/TR-15/007; US Government work, public domain";
inline constexpr const char* kRegenerateCommand =
    "build/bin/bodyfit ansur-stats --ansur data/ansur2 --out data/ansur2_stats.json";

// A parsed CSV: the header and the records, cells as raw bytes (latin-1 passes through).
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<std::size_t> rowLines;  // the 1-based line on which each row starts
};

// RFC 4180 CSV: comma-separated, LF or CRLF records, fields optionally in double quotes (which
// may hold commas, line breaks and "" for a quote). A leading UTF-8 BOM and blank lines are
// skipped. kModelFormat naming `sourceName` and the line on an unterminated quote, text after a
// closing quote, or a row whose field count differs from the header's.
Result<CsvTable> parseCsv(const std::string& text, const std::string& sourceName);

// One file's subjects reduced to kVariables.
struct AnsurSample {
  std::string path;
  std::size_t rowCount = 0;
  // values[subject][variable], in kVariables order; nullopt = missing (a 0 cell).
  std::vector<std::vector<std::optional<double>>> values;
};

// kIo naming the path when the file cannot be read; kModelFormat naming the column and the file
// when a column is missing (or appears twice); kModelFormat naming the file, row and column when
// a cell needed is not a non-negative number.
Result<AnsurSample> readAnsur(const std::string& csvPath);

// The statistics of one variable over the subjects that have it.
struct VariableSummary {
  std::size_t n = 0;
  double mean = 0, sd = 0, min = 0, max = 0, p01 = 0, p99 = 0;
};

struct SexStatistics {
  std::string sex;         // "female" or "male"
  std::string sourceFile;  // the CSV's file name (no folder)
  std::size_t rowCount = 0;
  std::vector<VariableSummary> variables;  // kVariables order
  std::size_t completeCases = 0;           // subjects with every variable present
  // Over the complete cases, kVariables order.
  std::vector<std::vector<double>> covariance;
  std::vector<std::vector<double>> correlation;
};

// kModelFormat naming the file when a variable has fewer than 2 values, there are fewer than 2
// complete cases, or a variable is constant over them (its correlations are undefined).
Result<SexStatistics> computeStatistics(const AnsurSample& sample, const std::string& sex);

// Reads and computes both kSourceFiles from `folder`, in kSourceFiles order.
Result<std::vector<SexStatistics>> computeFolderStatistics(const std::string& folder);

// Rounds to 6 significant digits (the precision written to JSON); 0 stays +0.
double roundSignificant(double value);

// Pretty-printed JSON (2-space indent, trailing newline) with a fixed key order and every number
// rounded to 6 significant digits, so the same input always gives the same bytes.
std::string toJson(const std::vector<SexStatistics>& sexes);

}  // namespace bodyfit::ansur
