#include "io/file_io.h"

#include <filesystem>
#include <fstream>
#include <iterator>

namespace bodyfit::io {
namespace fs = std::filesystem;

Result<std::vector<uint8_t>> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(ErrorCode::kIo, "cannot open '" + path + "' for reading");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) return Status(ErrorCode::kIo, "error while reading '" + path + "'");
  return bytes;
}

Result<std::string> readTextFile(const std::string& path) {
  BODYFIT_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, readFile(path));
  return std::string(bytes.begin(), bytes.end());
}

Status writeFile(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::error_code ec;
  const fs::path target(path);
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  const fs::path temp = target.string() + ".tmp";
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) return Status(ErrorCode::kIo, "cannot open '" + path + "' for writing");
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    if (!out.flush()) return Status(ErrorCode::kIo, "error while writing '" + path + "'");
  }
  fs::rename(temp, target, ec);
  if (ec)
    return Status(ErrorCode::kIo,
                  "cannot move '" + temp.string() + "' to '" + path + "': " + ec.message());
  return Status::ok();
}

Status writeTextFile(const std::string& path, const std::string& text) {
  return writeFile(path, std::vector<uint8_t>(text.begin(), text.end()));
}

}  // namespace bodyfit::io
