// Factor values for MakeHuman's body mixing. The rules are facts about the data, restated in
// ../shared/docs/MAKEHUMAN.md ("Making a body"); no MakeHuman code is used.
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

}  // namespace

Result<std::vector<double>> evaluateFactors(const std::vector<std::string>& factors,
                                            const std::map<std::string, double>& sliders) {
  auto slider = [&](const std::string& name, double& out) {
    auto it = sliders.find(name);
    if (it == sliders.end()) return false;
    out = it->second;
    return true;
  };
  double g = 0, a = 0, af = 0, as = 0, ca = 0;
  const bool haveMacros = slider("gender", g) && slider("age", a) && slider("african", af) &&
                          slider("asian", as) && slider("caucasian", ca);
  const double raceSum = af + as + ca;

  std::vector<double> values;
  values.reserve(factors.size());
  for (const std::string& f : factors) {
    const std::size_t colon = f.rfind(':');
    if (colon != std::string::npos) {  // one side of a simple modifier
      double v = 0;
      const std::string side = f.substr(colon + 1);
      if (!slider(f.substr(0, colon), v) || (side != "incr" && side != "decr"))
        return Status(ErrorCode::kInvalidArgument, "unknown modifier factor '" + f + "'");
      values.push_back(side == "incr" ? std::max(0.0, v) : std::max(0.0, -v));
      continue;
    }
    if (!haveMacros)
      return Status(ErrorCode::kInvalidArgument, "macro sliders missing for factor '" + f + "'");
    if (f == "male") {
      values.push_back(g);
      continue;
    }
    if (f == "female") {
      values.push_back(1 - g);
      continue;
    }
    const AgeFactors age = ageFactors(a);
    if (f == "baby") {
      values.push_back(age.baby);
      continue;
    }
    if (f == "child") {
      values.push_back(age.child);
      continue;
    }
    if (f == "young") {
      values.push_back(age.young);
      continue;
    }
    if (f == "old") {
      values.push_back(age.old);
      continue;
    }
    if (f == "african" || f == "asian" || f == "caucasian") {
      if (!(raceSum > 0))
        return Status(ErrorCode::kInvalidArgument,
                      "at least one of african, asian, caucasian must be > 0");
      values.push_back((f == "african" ? af : f == "asian" ? as : ca) / raceSum);
      continue;
    }
    // "<min|average|max><suffix>", suffix naming the slider; proportions use their own words.
    struct Family {
      const char* suffix;
      const char* slider;
    };
    static const Family kFamilies[] = {{"muscle", "muscle"},
                                       {"weight", "weight"},
                                       {"height", "height"},
                                       {"cup", "breastsize"},
                                       {"firmness", "breastfirmness"}};
    bool found = false;
    for (const Family& fam : kFamilies) {
      const std::string suffix = fam.suffix;
      if (f.size() <= suffix.size() || f.compare(f.size() - suffix.size(), suffix.size(), suffix))
        continue;
      const std::string level = f.substr(0, f.size() - suffix.size());
      double x = 0;
      if (!slider(fam.slider, x)) break;
      const Triple t = minAverageMax(x);
      if (level == "min")
        values.push_back(t.min), found = true;
      else if (level == "average")
        values.push_back(t.average), found = true;
      else if (level == "max")
        values.push_back(t.max), found = true;
      break;
    }
    if (!found) {
      double x = 0;
      if ((f == "uncommonproportions" || f == "regularproportions" || f == "idealproportions") &&
          slider("proportions", x)) {
        const Triple t = minAverageMax(x);
        values.push_back(f == "uncommonproportions"  ? t.min
                         : f == "regularproportions" ? t.average
                                                     : t.max);
        found = true;
      }
    }
    if (!found) return Status(ErrorCode::kInvalidArgument, "unknown factor '" + f + "'");
  }
  return values;
}

}  // namespace bodyfit
