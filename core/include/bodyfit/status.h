// Status and Result<T>: how bodyfit reports failures on user data and model bytes.
//
// Anything that can fail on input it does not control returns a Status or a Result<T>; it never
// throws and never returns NaN geometry. Programmer errors (broken invariants) are asserts.
// Modelled on draco's Status / StatusOr and absl's RETURN_IF_ERROR.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

namespace bodyfit {

// Stable names: they cross into JavaScript as strings (BodyfitError.code) and must not change.
enum class ErrorCode {
  kOk,
  kInvalidArgument,        // a value or name the caller passed is not acceptable
  kMeasurementOutOfRange,  // a measurement outside its documented plausible range
  kModelFormat,            // model / basis / mesh bytes are malformed, truncated or corrupt
  kModelVersion,           // bytes of a format version this build does not read
  kNoIntersection,         // a measurement plane misses the body
  kOptimizationFailed,     // a solver did not produce a usable result
  kTopology,               // a mesh is not closed / manifold / consistently oriented as required
  kIo,                     // a file could not be read or written (tools only; the core does no I/O)
  kCancelled,              // the caller asked to stop
  kSizeChart,  // a size chart is malformed or inconsistent (the message names the field)
};
// The last enumerator, for code that lists every code (keep it in step when adding one).
inline constexpr ErrorCode kLastErrorCode = ErrorCode::kSizeChart;

// The stable string name of a code, e.g. "InvalidArgument".
const char* errorCodeName(ErrorCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status ok() { return Status(); }

  bool isOk() const { return code_ == ErrorCode::kOk; }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "InvalidArgument: <message>", or "Ok".
  std::string toString() const;

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::string message_;
};

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design, like StatusOr
  Result(Status status) : status_(std::move(status)) {  // NOLINT
    assert(!status_.isOk() && "a Result built from a Status must carry an error");
  }

  bool isOk() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  const T& value() const& {
    assert(isOk());
    return *value_;
  }
  T& value() & {
    assert(isOk());
    return *value_;
  }
  T&& value() && {
    assert(isOk());
    return std::move(*value_);
  }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace bodyfit

#define BODYFIT_CONCAT_INNER_(a, b) a##b
#define BODYFIT_CONCAT_(a, b) BODYFIT_CONCAT_INNER_(a, b)

// Returns the Status of `expr` from the enclosing function if it is an error.
#define BODYFIT_RETURN_IF_ERROR(expr)                    \
  do {                                                   \
    ::bodyfit::Status bodyfit_status_ = (expr);          \
    if (!bodyfit_status_.isOk()) return bodyfit_status_; \
  } while (0)

// `lhs = value of expr`, or returns its Status from the enclosing function.
#define BODYFIT_ASSIGN_OR_RETURN(lhs, expr)                     \
  auto BODYFIT_CONCAT_(bodyfit_result_, __LINE__) = (expr);     \
  if (!BODYFIT_CONCAT_(bodyfit_result_, __LINE__).isOk())       \
    return BODYFIT_CONCAT_(bodyfit_result_, __LINE__).status(); \
  lhs = std::move(BODYFIT_CONCAT_(bodyfit_result_, __LINE__)).value()
