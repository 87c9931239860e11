// What the estimator's parts share inside core/src/fit: the Estimator's state (the model, the
// measurement engine, the parts built on first use) and the requests of one estimate.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "bodyfit/estimate.h"
#include "bodyfit/measure.h"
#include "bodyfit/refine.h"
#include "bodyfit/self_intersection.h"
#include "fit/tuning.h"
#include "fit/untangle.h"
#include "util/stopwatch.h"

namespace bodyfit {
namespace fit {

using Clock = SteadyClock;
using bodyfit::msSince;

// √(Σ w_k² / σ_k²): how far PCA weights lie from the model's mean, in its own spread.
inline double mahalanobis(const ShapeModel& model, const Eigen::VectorXd& w) {
  return std::sqrt(w.cwiseProduct(w).cwiseQuotient(model.variances()).sum());
}

// One estimate's requests as model indices.
struct Requests {
  std::vector<int> given;  // measurement indices, in the order of `targets`
  std::vector<double> targets;
};

// A part built on first use, once, thread-safe. What only the pca and full stages need is built
// so, out of create(): a first (linear) body does not wait for it (what that saves a cold load:
// docs/performance-notes.md).
template <typename T>
class Lazy {
 public:
  template <typename Make>
  const T& get(Make&& make) const {
    std::call_once(once_, [&] {
      value_.emplace(make());
      ready_ = true;
    });
    return *value_;
  }
  bool ready() const { return ready_.load(); }

 private:
  mutable std::once_flag once_;
  mutable std::optional<T> value_;
  mutable std::atomic<bool> ready_{false};
};

}  // namespace fit

struct Estimator::Impl {
  explicit Impl(ShapeModel m) : model(std::move(m)) {}
  ShapeModel model;
  Mesh templateMesh;
  std::unique_ptr<Measurer> measurer;
  std::vector<double> allowance;  // per measurement (mm; kg for body_mass)

  // The one test of a request being met: |achieved − requested| within the measurement's
  // ISO 20685-1 allowance.
  bool withinAllowance(int measurement, double error) const {
    return std::abs(error) <= allowance[static_cast<std::size_t>(measurement)];
  }

  // The basis again, row-major and in float (half the memory of a double copy): stage 1's
  // Jacobian reads it a vertex at a time. Float is enough for a search direction; every step is
  // re-measured on the exact body.
  using BasisRows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const BasisRows& basisRows() const {
    return basisRows_.get([&] { return BasisRows(model.basis().cast<float>()); });
  }

  // Null when the model's definitions lack the landmarks that bound the head, hands and feet.
  const fit::Untangler* untangler() const {
    return untangler_
        .get([&] {
          std::unique_ptr<fit::Untangler> u;
          auto exempt = contactExemptVertices(templateMesh, model.definitions());
          if (exempt.isOk())
            u = std::make_unique<fit::Untangler>(
                templateMesh, trianglesWithAllVertices(templateMesh, exempt.value()));
          return u;
        })
        .get();
  }

  // Stage 2's factored smoothness prior: most of what create() used to cost
  // (docs/performance-notes.md), and the linear and pca stages do not need it.
  Result<const Refiner*> refiner() const {
    const Result<Refiner>& r =
        refiner_.get([&] { return Refiner::create(templateMesh, *measurer); });
    if (!r.isOk()) return r.status();
    return &r.value();
  }
  bool refinerReady() const { return refiner_.ready(); }

 private:
  fit::Lazy<BasisRows> basisRows_;
  fit::Lazy<std::unique_ptr<fit::Untangler>> untangler_;
  fit::Lazy<Result<Refiner>> refiner_;
};

}  // namespace bodyfit
