#include "bodyfit/status.h"

namespace bodyfit {

const char* errorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kOk:
      return "Ok";
    case ErrorCode::kInvalidArgument:
      return "InvalidArgument";
    case ErrorCode::kMeasurementOutOfRange:
      return "MeasurementOutOfRange";
    case ErrorCode::kModelFormat:
      return "ModelFormat";
    case ErrorCode::kModelVersion:
      return "ModelVersion";
    case ErrorCode::kNoIntersection:
      return "NoIntersection";
    case ErrorCode::kOptimizationFailed:
      return "OptimizationFailed";
    case ErrorCode::kTopology:
      return "Topology";
    case ErrorCode::kIo:
      return "Io";
    case ErrorCode::kCancelled:
      return "Cancelled";
    case ErrorCode::kSizeChart:
      return "SizeChart";
  }
  return "Unknown";
}

std::string Status::toString() const {
  if (isOk()) return "Ok";
  return std::string(errorCodeName(code_)) + ": " + message_;
}

}  // namespace bodyfit
