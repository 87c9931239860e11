// Little-endian byte writing and bounds-checked reading, and the envelope every one of bodyfit's
// binary formats (the mesh codec, the body basis, the shape model) shares: an 8-byte magic, a
// uint32 format version, the format's own bytes, and a uint32 FNV-1a checksum (fnv1a32) of every
// byte before it. Every target bodyfit builds for (x86-64, wasm32) is little-endian, so values
// are copied as-is.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "bodyfit/mesh_codec.h"
#include "bodyfit/status.h"

namespace bodyfit::io {

static_assert(sizeof(float) == 4, "bodyfit's formats store IEEE float32");

// One of the binary formats, as its envelope and its messages name it.
struct ContainerFormat {
  const char* name;   // starts every error message: "shape model", "body basis", "mesh bytes"
  const char* what;   // what a file of it is: "a bodyfit shape model file"
  const char* magic;  // 8 bytes
  uint32_t version;   // the version this build writes and reads
};
constexpr std::size_t kEnvelopeBytes = 8 + 4 + 4;  // magic, version, checksum

inline Status formatError(const ContainerFormat& f, const std::string& what) {
  return Status(ErrorCode::kModelFormat, std::string(f.name) + ": " + what);
}

class ByteWriter {
 public:
  template <typename T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const uint8_t*>(&value);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  template <typename T>
  void putArray(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const uint8_t*>(values.data());
    bytes_.insert(bytes_.end(), p, p + values.size() * sizeof(T));
  }
  void putBytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const uint8_t*>(data);
    bytes_.insert(bytes_.end(), p, p + n);
  }
  void alignTo4() {
    while (bytes_.size() % 4) bytes_.push_back(0);
  }
  // The envelope: magic and version first, the checksum of everything written last.
  void putMagicAndVersion(const ContainerFormat& f) {
    putBytes(f.magic, 8);
    put(f.version);
  }
  std::vector<uint8_t> finishWithChecksum() {
    put(fnv1a32(bytes_.data(), bytes_.size()));
    return std::move(bytes_);
  }
  std::size_t size() const { return bytes_.size(); }
  std::vector<uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

// Reads forward through [data, data + size); every read reports whether the bytes were there.
class ByteReader {
 public:
  ByteReader(const uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  template <typename T>
  bool get(T& out) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (remaining() < sizeof(T)) return false;
    std::memcpy(&out, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  template <typename T>
  bool getArray(std::size_t count, std::vector<T>& out) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (count > remaining() / sizeof(T)) return false;
    out.resize(count);
    if (count) std::memcpy(out.data(), data_ + pos_, count * sizeof(T));
    pos_ += count * sizeof(T);
    return true;
  }
  bool getString(std::size_t n, std::string& out) {
    if (n > remaining()) return false;
    out.assign(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return true;
  }
  bool alignTo4() {
    const std::size_t pad = (4 - pos_ % 4) % 4;
    if (pad > remaining()) return false;
    pos_ += pad;
    return true;
  }
  // Moves to an absolute position; false, and not moved, past the end.
  bool seek(std::size_t position) {
    if (position > size_) return false;
    pos_ = position;
    return true;
  }
  std::size_t position() const { return pos_; }
  std::size_t remaining() const { return size_ - pos_; }

 private:
  const uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// The envelope of [data, data + size), checked up to the version: ModelFormat when it is too
// short to hold one or its magic is another's, ModelVersion naming both versions for another
// version. The checksum is left to checksumMatches, each format checking it where its messages
// want it. On success the returned reader stands after the version; it reads up to the checksum.
inline Result<ByteReader> openContainer(const uint8_t* data, std::size_t size,
                                        const ContainerFormat& f) {
  if (data == nullptr || size < kEnvelopeBytes)
    return formatError(f, "truncated (" + std::to_string(size) + " bytes, not even the " +
                              std::to_string(kEnvelopeBytes) + " of an empty file)");
  ByteReader r(data, size - 4);
  std::string magic;
  uint32_t version = 0;
  r.getString(8, magic);
  if (std::memcmp(magic.data(), f.magic, 8) != 0)
    return formatError(f, std::string("wrong magic (not ") + f.what + ")");
  r.get(version);
  if (version != f.version)
    return Status(ErrorCode::kModelVersion, std::string(f.name) + ": format version " +
                                                std::to_string(version) + ", this build reads " +
                                                std::to_string(f.version));
  return r;
}

// Whether the last 4 bytes of [data, data + size) are the checksum of those before them.
inline bool checksumMatches(const uint8_t* data, std::size_t size) {
  if (size < 4) return false;
  uint32_t stored = 0;
  std::memcpy(&stored, data + size - 4, 4);
  return stored == fnv1a32(data, size - 4);
}

}  // namespace bodyfit::io
