// Size charts built ISO 8559-3-style from ANSUR II, and the subjects that evaluate them.
//
// The subjects of each sex are split by row: even rows (0, 2, 4 … in file order) build the charts,
// odd rows are kept for evaluation (tools/sizing/sizing_eval.h). A chart fixes 40 mm intervals of
// its primary dimension over the build half's 1st–99th percentiles (aligned to multiples of 40 mm,
// the smallest size open below and the largest open above, as ISO 8559-2 allows); each secondary
// dimension's interval is 40 mm wide, centred on its least-squares regression on the primary at
// the primary interval's centre. Sizes are labelled by that centre in cm (ISO 8559-2 designates a
// size by its primary body measurement).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "bodyfit/status.h"

namespace bodyfit::sizing_tools {

// One ANSUR II subject: catalogue name → value (mm; body_mass kg); missing values are absent.
struct Subject {
  std::size_t row = 0;  // 0-based data row in the CSV
  std::map<std::string, double> values;
};

struct SubjectHalves {
  std::vector<Subject> build, evaluation;
};

// Reads `folder`/ANSUR_II_{FEMALE,MALE}_Public.csv for "female" / "male" and splits it by row.
Result<SubjectHalves> readSubjectHalves(const std::string& folder, const std::string& sex);

struct ChartSpec {
  const char* file;  // under data/size-charts/
  const char* name;
  const char* garment;
  const char* sex;
  const char* primary;
  double primaryWeight;
  std::vector<std::pair<const char*, double>> secondaries;  // measurement, weight
};

// The four charts `bodyfit size-charts` writes: women's tops (bust), women's trousers (waist),
// men's shirts (chest), men's trousers (waist).
const std::vector<ChartSpec>& ansurChartSpecs();

// The chart as `bodyfit-sizechart/1` JSON (cm, 0.1 cm), from the build half. InvalidArgument when
// a dimension has fewer than 10 subjects.
Result<std::string> buildChart(const ChartSpec& spec, const std::vector<Subject>& build);

}  // namespace bodyfit::sizing_tools
