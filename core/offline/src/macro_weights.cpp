// Factor values for MakeHuman's body mixing. The rules are facts about the data, restated in
// docs/makehuman.md §4 ("Making a body"); no MakeHuman code is used.
#include <algorithm>
#include <cmath>
#include <string>

#include "bodyfit/body_basis.h"

namespace bodyfit {
namespace {

struct Triple {
  double min, average, max;
};

// Sliders in [0, 1] whose targets come in min / (average) / max variants.
Triple minAverageMax(double x) {
  const double max = std::max(0.0, 2 * x - 1);
  const double min = std::max(0.0, 1 - 2 * x);
  return {min, 1 - std::max(max, min), max};
}

struct AgeFactors {
  double baby, child, young, old;
};

AgeFactors ageFactors(double a) {
  if (a < 0.5) {
    const double young = std::max(0.0, 3.2 * (a - 0.1875));
    return {std::max(0.0, 1 - 5.333 * a), std::max(0.0, std::min(1.0, 5.333 * a) - young), young,
            0.0};
  }
  const double old = 2 * a - 1;
  return {0.0, 0.0, 1 - old, old};
}

// Every macro token's value: the token vocabulary of MakeHuman's target file names
// (target-category-data.json), computed once per call.
Result<std::map<std::string, double>> macroTokens(const std::map<std::string, double>& sliders) {
  auto get = [&](const char* name) {
    auto it = sliders.find(name);
    return it == sliders.end() ? std::nan("") : it->second;
  };
  const double g = get("gender");
  const double african = get("african"), asian = get("asian"), caucasian = get("caucasian");
  const double raceSum = african + asian + caucasian;
  if (!(raceSum > 0))
    return Status(ErrorCode::kInvalidArgument,
                  "at least one of african, asian, caucasian must be > 0");
  const AgeFactors age = ageFactors(get("age"));
  std::map<std::string, double> tokens = {{"male", g},
                                          {"female", 1 - g},
                                          {"baby", age.baby},
                                          {"child", age.child},
                                          {"young", age.young},
                                          {"old", age.old},
                                          {"african", african / raceSum},
                                          {"asian", asian / raceSum},
                                          {"caucasian", caucasian / raceSum}};
  // "<min|average|max><suffix>" for the three-level sliders; proportions use their own words.
  const struct {
    const char* slider;
    const char* min;
    const char* average;
    const char* max;
  } levels[] = {{"muscle", "minmuscle", "averagemuscle", "maxmuscle"},
                {"weight", "minweight", "averageweight", "maxweight"},
                {"height", "minheight", "averageheight", "maxheight"},
                {"breastsize", "mincup", "averagecup", "maxcup"},
                {"breastfirmness", "minfirmness", "averagefirmness", "maxfirmness"},
                {"proportions", "uncommonproportions", "regularproportions", "idealproportions"}};
  for (const auto& l : levels) {
    const Triple t = minAverageMax(get(l.slider));
    tokens[l.min] = t.min;
    tokens[l.average] = t.average;
    tokens[l.max] = t.max;
  }
  for (const auto& [name, value] : tokens)
    if (!std::isfinite(value))
      return Status(ErrorCode::kInvalidArgument, "macro sliders missing for factor '" + name + "'");
  return tokens;
}

}  // namespace

Result<std::vector<double>> evaluateFactors(const std::vector<std::string>& factors,
                                            const std::map<std::string, double>& sliders) {
  std::map<std::string, double> tokens;
  std::vector<double> values;
  values.reserve(factors.size());
  for (const std::string& f : factors) {
    const std::size_t colon = f.rfind(':');
    if (colon != std::string::npos) {  // one side of a simple modifier: max(0, ±v)
      const std::string side = f.substr(colon + 1);
      auto it = sliders.find(f.substr(0, colon));
      if (it == sliders.end() || (side != "incr" && side != "decr"))
        return Status(ErrorCode::kInvalidArgument, "unknown modifier factor '" + f + "'");
      values.push_back(std::max(0.0, side == "incr" ? it->second : -it->second));
      continue;
    }
    if (tokens.empty()) {
      BODYFIT_ASSIGN_OR_RETURN(tokens, macroTokens(sliders));
    }
    auto it = tokens.find(f);
    if (it == tokens.end())
      return Status(ErrorCode::kInvalidArgument, "unknown factor '" + f + "'");
    values.push_back(it->second);
  }
  return values;
}

}  // namespace bodyfit
