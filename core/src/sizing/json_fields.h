// Typed reads of JSON fields that never throw (the wasm build may run without C++ exceptions):
// a missing or mistyped field is a Status whose message starts with the field's path, e.g.
// "sizes[2].label: must be a non-empty string".
#pragma once

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "bodyfit/status.h"

namespace bodyfit::sizing {

using nlohmann::json;

class FieldError {
 public:
  explicit FieldError(ErrorCode code) : code_(code) {}
  Status at(const std::string& path, const std::string& what) const {
    return Status(code_, (path.empty() ? std::string("(top level)") : path) + ": " + what);
  }

 private:
  ErrorCode code_;
};

inline std::string child(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
inline std::string item(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

// Parses `text` without exceptions; the error names the byte where parsing stopped.
inline Result<json> parseJson(const std::string& text, const FieldError& error) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return error.at("", "not valid JSON");
  if (!j.is_object()) return error.at("", "must be a JSON object");
  return j;
}

// Checks that `obj` has only `allowed` keys (or keys starting with "x-", for extensions).
template <std::size_t N>
Status onlyKeys(const json& obj, const std::string& path, const char* const (&allowed)[N],
                const FieldError& error) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    const std::string& key = it.key();
    if (key.rfind("x-", 0) == 0) continue;
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) return error.at(child(path, key), "unknown field");
  }
  return Status::ok();
}

inline Status readString(const json& obj, const std::string& path, const char* key,
                         std::string& out, const FieldError& error, bool required = true) {
  auto it = obj.find(key);
  if (it == obj.end()) return required ? error.at(child(path, key), "missing") : Status::ok();
  if (!it->is_string()) return error.at(child(path, key), "must be a string");
  out = it->get<std::string>();
  return Status::ok();
}

inline bool isFiniteNumber(const json& v) {
  return v.is_number() && std::isfinite(v.get<double>());
}

inline Status readNumber(const json& obj, const std::string& path, const char* key, double& out,
                         const FieldError& error, bool required = true) {
  auto it = obj.find(key);
  if (it == obj.end()) return required ? error.at(child(path, key), "missing") : Status::ok();
  if (!isFiniteNumber(*it)) return error.at(child(path, key), "must be a finite number");
  out = it->get<double>();
  return Status::ok();
}

// A number as people read it in a message: at most 6 significant digits (1e308 stays short).
inline std::string formatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace bodyfit::sizing
