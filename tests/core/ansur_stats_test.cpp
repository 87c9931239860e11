// ANSUR II statistics: the CSV reader, the per-sex statistics against values worked out by hand on
// tests/fixtures/ansur_mini, the errors, and (when the real survey is present) published facts
// and the committed data/ansur2_stats.json.
//
// Hand values for the fixture (female: 4 subjects, weightkg 0 in the second; male: 5 subjects,
// headcircumference 0 in the third):
//   female stature 1600 1620 1640 1660: mean 1630, SD sqrt(2000/3), p01 1600.6, p99 1659.4
//   female crotch_length (crotchlengthomphalion) 300 310 320 330: mean 315, SD sqrt(500/3)
//   female body_mass 60 - 70 65 (n = 3): mean 65, SD 5
//   female age 20 25 30 41: mean 29, SD sqrt(242/3)
//   female complete cases 1, 3, 4: stature deviations -100/3 20/3 80/3, mass -5 5 0:
//     cov = 200/2 = 100, var(stature) = (16800/9)/2 = 2800/3, r = 100/sqrt(2800/3 * 25) = sqrt(3/7)
//   male stature 1700 1750 1800 1760 1790: mean 1760, SD sqrt(6200/4), p01 1702, p99 1799.6
//   male head_circumference 560 570 - 580 575 (n = 4): mean 571.25, SD sqrt(218.75/3)
//   male body_mass 80 85.5 90.1 78 90.5: mean 84.82
//   male complete cases 1, 2, 4, 5: stature deviations -50 0 10 40, head -11.25 -1.25 8.75 3.75:
//     cross sum 800, cov = 800/3, r = 800/sqrt(4200 * 218.75)
#include "ansur/ansur_stats.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "io/file_io.h"

namespace bodyfit::ansur {
namespace {
namespace fs = std::filesystem;

const std::string kMiniDir = BODYFIT_FIXTURES_DIR "/ansur_mini";
constexpr double kTol = 1e-9;

std::size_t index(const std::string& name) {
  for (std::size_t j = 0; j < kVariables.size(); ++j)
    if (name == kVariables[j].name) return j;
  ADD_FAILURE() << "no variable " << name;
  return 0;
}

std::string tempPath(const std::string& name) {
  return (fs::path(::testing::TempDir()) / name).string();
}

// The fixture's female file with `from` replaced by `to` (first occurrence), written to a temp
// file.
std::string writeEditedFemale(const std::string& name, const std::string& from,
                              const std::string& to) {
  auto text = io::readTextFile(kMiniDir + "/ANSUR_II_FEMALE_Public.csv");
  EXPECT_TRUE(text.isOk());
  std::string edited = text.value();
  const std::size_t at = edited.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  edited.replace(at, from.size(), to);
  const std::string path = tempPath(name);
  EXPECT_TRUE(io::writeTextFile(path, edited).isOk());
  return path;
}

SexStatistics fixtureStats(const char* file, const char* sex) {
  auto sample = readAnsur(kMiniDir + "/" + file);
  EXPECT_TRUE(sample.isOk()) << sample.status().toString();
  auto stats = computeStatistics(sample.value(), sex);
  EXPECT_TRUE(stats.isOk()) << stats.status().toString();
  return stats.value();
}

TEST(AnsurCsv, ReadsQuotedFieldsCrlfAndLatin1) {
  const std::string text =
      "\"a\",\"b, c\",d\r\n1,\"x \"\"y\"\", z\",\"Montr\xE9"
      "al\r\nQC\"\r\n\r\n2,,\"\"\n3,4,5";
  auto table = parseCsv(text, "t.csv");
  ASSERT_TRUE(table.isOk()) << table.status().toString();
  const CsvTable& t = table.value();
  EXPECT_EQ(t.header, (std::vector<std::string>{"a", "b, c", "d"}));
  ASSERT_EQ(t.rows.size(), 3u);  // the blank line is skipped
  EXPECT_EQ(t.rows[0], (std::vector<std::string>{"1", "x \"y\", z",
                                                 "Montr\xE9"
                                                 "al\r\nQC"}));
  EXPECT_EQ(t.rows[1], (std::vector<std::string>{"2", "", ""}));
  EXPECT_EQ(t.rows[2], (std::vector<std::string>{"3", "4", "5"}));  // no final line break
  EXPECT_EQ(t.rowLines, (std::vector<std::size_t>{2, 5, 6}));
}

TEST(AnsurCsv, RejectsMalformedText) {
  for (const char* bad : {"a,b\n1,\"2\n", "a,b\n1,\"2\"x\n", "a,b\n1,2,3\n", "a,b\n1\n", ""}) {
    auto table = parseCsv(bad, "bad.csv");
    ASSERT_FALSE(table.isOk()) << bad;
    EXPECT_EQ(table.status().code(), ErrorCode::kModelFormat);
    EXPECT_NE(table.status().message().find("bad.csv"), std::string::npos);
  }
  EXPECT_NE(parseCsv("a,b\n1,2\n3\n", "x.csv").status().message().find("line 3"),
            std::string::npos);
}

TEST(AnsurStats, MappingTableFollowsTheCatalogue) {
  const std::vector<std::string> catalogue = {"stature",
                                              "cervicale_height",
                                              "waist_height",
                                              "crotch_height",
                                              "knee_height",
                                              "shoulder_breadth",
                                              "hip_breadth",
                                              "upper_arm_length",
                                              "forearm_length",
                                              "arm_length",
                                              "back_waist_length",
                                              "crotch_length",
                                              "head_circumference",
                                              "neck_circumference",
                                              "shoulder_circumference",
                                              "chest_circumference",
                                              "waist_circumference",
                                              "hip_circumference",
                                              "thigh_circumference",
                                              "calf_circumference",
                                              "ankle_circumference",
                                              "upper_arm_circumference",
                                              "wrist_circumference",
                                              "body_mass"};
  std::vector<std::string> expected;
  for (const std::string& name : catalogue)
    if (name != kOmitted[0].name) expected.push_back(name);
  expected.push_back("age");
  std::vector<std::string> names;
  for (const Variable& v : kVariables) names.push_back(v.name);
  EXPECT_EQ(names, expected);
  EXPECT_STREQ(kOmitted[0].name, "upper_arm_circumference");
  EXPECT_EQ(kVariables[index("body_mass")].scale, 0.1);
  EXPECT_STREQ(kVariables[index("crotch_length")].column, "crotchlengthomphalion");
}

TEST(AnsurStats, FixtureMeansSdsAndRanges) {
  const SexStatistics f = fixtureStats("ANSUR_II_FEMALE_Public.csv", "female");
  EXPECT_EQ(f.rowCount, 4u);
  const VariableSummary& stature = f.variables[index("stature")];
  EXPECT_EQ(stature.n, 4u);
  EXPECT_NEAR(stature.mean, 1630.0, kTol);
  EXPECT_NEAR(stature.sd, std::sqrt(2000.0 / 3.0), kTol);
  EXPECT_NEAR(stature.min, 1600.0, kTol);
  EXPECT_NEAR(stature.max, 1660.0, kTol);
  EXPECT_NEAR(stature.p01, 1600.6, kTol);
  EXPECT_NEAR(stature.p99, 1659.4, kTol);
  const VariableSummary& crotch = f.variables[index("crotch_length")];
  EXPECT_NEAR(crotch.mean, 315.0, kTol);
  EXPECT_NEAR(crotch.sd, std::sqrt(500.0 / 3.0), kTol);
  const VariableSummary& age = f.variables[index("age")];
  EXPECT_NEAR(age.mean, 29.0, kTol);
  EXPECT_NEAR(age.sd, std::sqrt(242.0 / 3.0), kTol);

  const SexStatistics m = fixtureStats("ANSUR_II_MALE_Public.csv", "male");
  EXPECT_EQ(m.rowCount, 5u);
  const VariableSummary& mStature = m.variables[index("stature")];
  EXPECT_NEAR(mStature.mean, 1760.0, kTol);
  EXPECT_NEAR(mStature.sd, std::sqrt(1550.0), kTol);
  EXPECT_NEAR(mStature.p01, 1702.0, kTol);
  EXPECT_NEAR(mStature.p99, 1799.6, kTol);
  EXPECT_NEAR(m.variables[index("body_mass")].mean, 84.82, kTol);  // weightkg / 10
  EXPECT_NEAR(m.variables[index("crotch_length")].sd, std::sqrt(92.5), kTol);
}

TEST(AnsurStats, MissingValueLeavesOnlyThatMeasurement) {
  const SexStatistics f = fixtureStats("ANSUR_II_FEMALE_Public.csv", "female");
  const VariableSummary& mass = f.variables[index("body_mass")];
  EXPECT_EQ(mass.n, 3u);  // the 0 is dropped, not averaged in
  EXPECT_NEAR(mass.mean, 65.0, kTol);
  EXPECT_NEAR(mass.sd, 5.0, kTol);
  EXPECT_NEAR(mass.min, 60.0, kTol);
  EXPECT_EQ(f.variables[index("stature")].n, 4u);  // the same subject still counts here
  EXPECT_EQ(f.completeCases, 3u);

  const SexStatistics m = fixtureStats("ANSUR_II_MALE_Public.csv", "male");
  const VariableSummary& head = m.variables[index("head_circumference")];
  EXPECT_EQ(head.n, 4u);
  EXPECT_NEAR(head.mean, 571.25, kTol);
  EXPECT_NEAR(head.sd, std::sqrt(218.75 / 3.0), kTol);
  EXPECT_EQ(m.completeCases, 4u);
}

TEST(AnsurStats, CovarianceAndCorrelationUseCompleteCases) {
  const SexStatistics f = fixtureStats("ANSUR_II_FEMALE_Public.csv", "female");
  const std::size_t s = index("stature"), w = index("body_mass");
  EXPECT_NEAR(f.covariance[s][w], 100.0, kTol);
  EXPECT_NEAR(f.covariance[w][s], 100.0, kTol);
  EXPECT_NEAR(f.covariance[s][s], 2800.0 / 3.0, kTol);  // not sd^2: one subject fewer
  EXPECT_NEAR(f.covariance[w][w], 25.0, kTol);
  EXPECT_NEAR(f.correlation[s][w], std::sqrt(3.0 / 7.0), kTol);
  EXPECT_NEAR(f.correlation[w][s], std::sqrt(3.0 / 7.0), kTol);

  const SexStatistics m = fixtureStats("ANSUR_II_MALE_Public.csv", "male");
  const std::size_t h = index("head_circumference");
  EXPECT_NEAR(m.covariance[s][h], 800.0 / 3.0, kTol);
  EXPECT_NEAR(m.correlation[s][h], 800.0 / std::sqrt(4200.0 * 218.75), kTol);

  for (const SexStatistics* stats : {&f, &m})
    for (std::size_t a = 0; a < kVariables.size(); ++a) {
      EXPECT_EQ(stats->correlation[a][a], 1.0);
      for (std::size_t b = 0; b < kVariables.size(); ++b) {
        EXPECT_EQ(stats->covariance[a][b], stats->covariance[b][a]);
        EXPECT_LE(std::abs(stats->correlation[a][b]), 1.0);
      }
    }
}

TEST(AnsurStats, MissingFileIsIo) {
  const std::string path = kMiniDir + "/no_such_file.csv";
  auto sample = readAnsur(path);
  ASSERT_FALSE(sample.isOk());
  EXPECT_EQ(sample.status().code(), ErrorCode::kIo);
  EXPECT_NE(sample.status().message().find(path), std::string::npos);
  auto folder = computeFolderStatistics(kMiniDir + "/no_such_folder");
  ASSERT_FALSE(folder.isOk());
  EXPECT_EQ(folder.status().code(), ErrorCode::kIo);
  EXPECT_NE(folder.status().message().find("ANSUR_II_FEMALE_Public.csv"), std::string::npos);
}

TEST(AnsurStats, MissingColumnIsModelFormat) {
  const std::string path =
      writeEditedFemale("ansur_missing_column.csv", "\"waistbacklength\"", "\"waistback\"");
  auto sample = readAnsur(path);
  ASSERT_FALSE(sample.isOk());
  EXPECT_EQ(sample.status().code(), ErrorCode::kModelFormat);
  EXPECT_NE(sample.status().message().find("'waistbacklength'"), std::string::npos)
      << sample.status().message();
  EXPECT_NE(sample.status().message().find(path), std::string::npos);
}

TEST(AnsurStats, BadCellIsModelFormat) {
  // Row 3 of the female fixture (line 4) has stature 1640.
  const std::string path = writeEditedFemale("ansur_bad_cell.csv", ",1640,", ",16x0,");
  auto sample = readAnsur(path);
  ASSERT_FALSE(sample.isOk());
  EXPECT_EQ(sample.status().code(), ErrorCode::kModelFormat);
  const std::string& message = sample.status().message();
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("row 3"), std::string::npos) << message;
  EXPECT_NE(message.find("'stature'"), std::string::npos) << message;
  EXPECT_NE(message.find("16x0"), std::string::npos) << message;

  for (const char* cell : {",-1640,", ",,"}) {  // negative and empty are not "missing" either
    auto other = readAnsur(writeEditedFemale("ansur_bad_cell2.csv", ",1640,", cell));
    ASSERT_FALSE(other.isOk()) << cell;
    EXPECT_EQ(other.status().code(), ErrorCode::kModelFormat);
  }
}

TEST(AnsurStats, JsonIsDeterministicAndDocumented) {
  auto sexes = computeFolderStatistics(kMiniDir);
  ASSERT_TRUE(sexes.isOk()) << sexes.status().toString();
  const std::string text = toJson(sexes.value());
  EXPECT_EQ(text, toJson(sexes.value()));
  EXPECT_EQ(text.back(), '\n');
  const nlohmann::json json = nlohmann::json::parse(text);
  EXPECT_EQ(json["attribution"], kAttribution);
  EXPECT_EQ(json["regenerate"], kRegenerateCommand);
  EXPECT_EQ(json["sources"][0]["file"], "ANSUR_II_FEMALE_Public.csv");
  EXPECT_EQ(json["sources"][1]["rows"], 5);
  EXPECT_EQ(json["omitted"][0]["name"], "upper_arm_circumference");
  EXPECT_EQ(json["variables"][index("crotch_length")]["ansur"], "crotchlengthomphalion");
  EXPECT_EQ(json["variables"][index("body_mass")]["ansur"], "weightkg / 10");
  EXPECT_EQ(json["variables"][index("body_mass")]["unit"], "kg");
  const nlohmann::json& female = json["sexes"]["female"];
  EXPECT_EQ(female["measurements"]["body_mass"]["n"], 3);
  EXPECT_EQ(female["complete_cases"], 3);
  EXPECT_EQ(female["measurements"]["stature"]["sd"], roundSignificant(std::sqrt(2000.0 / 3.0)));
  EXPECT_EQ(female["correlation"].size(), kVariables.size());
  // 6 significant digits in the text: sqrt(3/7) = 0.6546536707...
  EXPECT_NE(text.find("0.654654"), std::string::npos);
  EXPECT_EQ(text.find("0.6546536"), std::string::npos);
  EXPECT_EQ(roundSignificant(1234.5678), 1234.57);
  EXPECT_EQ(roundSignificant(-0.0), 0.0);
  EXPECT_FALSE(std::signbit(roundSignificant(-1e-300 * 1e-300)));
}

TEST(AnsurStats, CliWritesTheStatistics) {
  const std::string out = tempPath("ansur_mini_stats.json");
  const std::string command = std::string(BODYFIT_CLI_PATH) + " ansur-stats --ansur " + kMiniDir +
                              " --out " + out + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  std::array<char, 4096> buffer{};
  while (std::fgets(buffer.data(), buffer.size(), pipe)) output += buffer.data();
  const int status = pclose(pipe);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << output;
  EXPECT_NE(output.find("4 female, 5 male"), std::string::npos) << output;
  auto written = io::readTextFile(out);
  ASSERT_TRUE(written.isOk());
  auto sexes = computeFolderStatistics(kMiniDir);
  ASSERT_TRUE(sexes.isOk());
  EXPECT_EQ(written.value(), toJson(sexes.value()));

  FILE* bad = popen((std::string(BODYFIT_CLI_PATH) + " ansur-stats 2>&1").c_str(), "r");
  ASSERT_NE(bad, nullptr);
  output.clear();
  while (std::fgets(buffer.data(), buffer.size(), bad)) output += buffer.data();
  EXPECT_EQ(WEXITSTATUS(pclose(bad)), 1);
  EXPECT_NE(output.find("InvalidArgument"), std::string::npos) << output;
}

// ---- The real survey (data/ansur2, committed with its provenance) ----

std::string realAnsurDir() { return BODYFIT_DATA_DIR "/ansur2"; }

// Same keys, strings and integers; doubles within a last-digit flip of the 6-digit rounding (so
// a different compiler's summation order does not fail the check). Returns the first difference.
std::string firstDifference(const nlohmann::json& a, const nlohmann::json& b,
                            const std::string& where) {
  if (a.is_number_float() || b.is_number_float()) {
    if (!a.is_number() || !b.is_number()) return where + ": number vs non-number";
    const double x = a.get<double>(), y = b.get<double>();
    if (std::abs(x - y) > 1.5e-5 * std::max(std::abs(x), std::abs(y)) + 1e-12)
      return where + ": " + a.dump() + " vs " + b.dump();
    return "";
  }
  if (a.type() != b.type()) return where + ": different types";
  if (a.is_object()) {
    if (a.size() != b.size()) return where + ": different key counts";
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key())) return where + "." + it.key() + ": missing";
      const std::string d = firstDifference(it.value(), b[it.key()], where + "." + it.key());
      if (!d.empty()) return d;
    }
    return "";
  }
  if (a.is_array()) {
    if (a.size() != b.size()) return where + ": different lengths";
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string d = firstDifference(a[i], b[i], where + "[" + std::to_string(i) + "]");
      if (!d.empty()) return d;
    }
    return "";
  }
  return a == b ? "" : where + ": " + a.dump() + " vs " + b.dump();
}

TEST(AnsurRealData, MatchesPublishedFacts) {
  const std::string dir = realAnsurDir();
  auto sexes = computeFolderStatistics(dir);
  ASSERT_TRUE(sexes.isOk()) << sexes.status().toString();
  const SexStatistics& f = sexes.value()[0];
  const SexStatistics& m = sexes.value()[1];
  EXPECT_EQ(f.sex, "female");
  EXPECT_EQ(f.rowCount, 1986u);
  EXPECT_EQ(m.rowCount, 4082u);
  EXPECT_EQ(f.completeCases, 1986u);  // no 0 in any column used
  EXPECT_EQ(m.completeCases, 4082u);
  EXPECT_NEAR(f.variables[index("stature")].mean, 1629.0, 5.0);
  EXPECT_NEAR(m.variables[index("stature")].mean, 1756.0, 5.0);
  EXPECT_NEAR(f.variables[index("stature")].sd, 64.0, 5.0);
  EXPECT_NEAR(m.variables[index("stature")].sd, 69.0, 5.0);
  EXPECT_NEAR(f.variables[index("body_mass")].mean, 67.8, 2.0);
  EXPECT_NEAR(m.variables[index("body_mass")].mean, 85.5, 2.0);
  EXPECT_GE(f.variables[index("age")].min, 17.0);
  EXPECT_LE(m.variables[index("age")].max, 58.0);
  // Tall people have long legs: a loose sanity check of the correlations.
  EXPECT_GT(m.correlation[index("stature")][index("crotch_height")], 0.8);
  // Complete cases make the matrices positive definite: a Cholesky factor exists, even after
  // the 6-digit rounding of the JSON (the smallest pivot is ~0.016, far above the rounding).
  for (const SexStatistics* stats : {&f, &m}) {
    std::vector<std::vector<double>> a = stats->correlation;
    for (auto& row : a)
      for (double& v : row) v = roundSignificant(v);
    const std::size_t n = a.size();
    for (std::size_t j = 0; j < n; ++j) {
      for (std::size_t k = 0; k < j; ++k) a[j][j] -= a[j][k] * a[j][k];
      ASSERT_GT(a[j][j], 1e-3) << stats->sex << " pivot " << j;
      a[j][j] = std::sqrt(a[j][j]);
      for (std::size_t i = j + 1; i < n; ++i) {
        for (std::size_t k = 0; k < j; ++k) a[i][j] -= a[i][k] * a[j][k];
        a[i][j] /= a[j][j];
      }
    }
  }
}

TEST(AnsurRealData, CommittedJsonIsWhatTheToolWrites) {
  const std::string dir = realAnsurDir();
  auto sexes = computeFolderStatistics(dir);
  ASSERT_TRUE(sexes.isOk()) << sexes.status().toString();
  auto committed = io::readTextFile(BODYFIT_DATA_DIR "/ansur2_stats.json");
  ASSERT_TRUE(committed.isOk()) << committed.status().toString();
  const std::string diff = firstDifference(nlohmann::json::parse(toJson(sexes.value())),
                                           nlohmann::json::parse(committed.value()), "$");
  EXPECT_EQ(diff, "") << "data/ansur2_stats.json is stale; regenerate it with `"
                      << kRegenerateCommand << "`";
}

}  // namespace
}  // namespace bodyfit::ansur
