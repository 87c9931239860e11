// Whole-file reads and writes for the tools (the core itself never touches the file system).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bodyfit/status.h"

namespace bodyfit::io {

// kIo naming the path when it cannot be opened or read.
Result<std::vector<uint8_t>> readFile(const std::string& path);
Result<std::string> readTextFile(const std::string& path);
// Creates missing parent folders; writes to a temporary name first, then renames, so a crash
// never leaves a half-written file behind.
Status writeFile(const std::string& path, const std::vector<uint8_t>& bytes);
Status writeTextFile(const std::string& path, const std::string& text);

}  // namespace bodyfit::io
