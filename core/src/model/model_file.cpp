// The shape model's file format (layout in bodyfit/model.h): written deterministically, read
// defensively. The bytes may come from anywhere (a download, a user's file, a fuzzer), so every
// header field's type is checked, every size is checked against the bytes actually present before
// anything is allocated or read, and nothing throws.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <type_traits>

#include "bodyfit/mesh_codec.h"
#include "bodyfit/model.h"
#include "bodyfit/vertex_codec.h"
#include "io/byte_io.h"
#include "model/basis_predictor.h"

namespace bodyfit {
namespace {

using ordered_json = nlohmann::ordered_json;

constexpr char kMagic[8] = {'B', 'F', 'M', 'O', 'D', 'E', 'L', 0};
constexpr io::ContainerFormat kFormat = {"shape model", "a bodyfit shape model file", kMagic,
                                         kShapeModelVersion};
// Version 1 (before the header and array checksums and the packed storage) is still read, so that
// `bodyfit pack-model` converts the models of that format; it is never written.
constexpr uint32_t kLegacyVersion = 1;
constexpr const char* kFormatName = "bodyfit shape model";
// Deep enough for any header this code writes (definitions nest 5 levels), shallow enough that
// serialising a hostile header again (recursive in nlohmann::json) cannot exhaust the stack.
constexpr int kMaxHeaderDepth = 32;
// Bounds that keep every size computation far from overflow (a body has ~13k vertices).
constexpr uint64_t kMaxCount = uint64_t{1} << 31;
// An encoded array may not claim to decode to more than this many times its encoded bytes (plus a
// little): the codec's best case is ~64 (a zero byte lane costs 2 bits per 16 vertices), so this
// bounds what a hostile table can make the reader allocate without refusing any real file.
constexpr uint64_t kMaxExpansion = 256, kMaxExpansionSlack = 4096;
constexpr const char* kVertexCodec = "meshopt-vertex-0";
constexpr const char* kIndexCodec = "meshopt-index-1";  // triangles: u32 [T, 3]
// Components per chunk of the packed basis: 2 × (x, y, z) int16 fill a 12-byte codec vertex with
// no padding, and 19 chunks let a prefix of the file give a body early (the file's order).
constexpr uint64_t kChunkComponents = 2;
// The basis chunks' transform before the vertex codec (basis_predictor.h), named in the header.
constexpr const char* kBasisPrediction = "parallelogram-and-neighbour-mean";

Status formatError(const std::string& what) { return io::formatError(kFormat, what); }

std::string dumpSafe(const ordered_json& j) {
  return j.dump(-1, ' ', false, ordered_json::error_handler_t::replace);
}

std::size_t align4(std::size_t n) { return (n + 3) & ~std::size_t{3}; }

// The loops over a file's bytes and arrays are kept out of line ([[gnu::noinline]]; in the wasm
// build Binaryen's inliner also needs wasm/CMakeLists.txt's limit). V8 compiles a wasm function
// whole, and a hot one again, whole, with its optimising compiler: out of line, what a hot loop
// makes it recompile is a small function, not the whole reader (docs/performance-notes.md).

// Nesting depth of JSON text, outside strings (a pre-check: the parser itself is iterative).
[[gnu::noinline]] int jsonDepth(const std::string& text) {
  int depth = 0, worst = 0;
  bool inString = false, escaped = false;
  for (char c : text) {
    if (inString) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        inString = false;
      continue;
    }
    if (c == '"') inString = true;
    if (c == '[' || c == '{') worst = std::max(worst, ++depth);
    if (c == ']' || c == '}') --depth;
  }
  return worst;
}

enum class Dtype { kF32, kF64, kU32, kI16, kI32, kU8 };
struct DtypeInfo {
  Dtype dtype;
  const char* name;
  std::size_t size;
};
constexpr DtypeInfo kDtypes[] = {{Dtype::kF32, "f32", 4}, {Dtype::kF64, "f64", 8},
                                 {Dtype::kU32, "u32", 4}, {Dtype::kI16, "i16", 2},
                                 {Dtype::kI32, "i32", 4}, {Dtype::kU8, "u8", 1}};

const DtypeInfo& info(Dtype d) {
  for (const DtypeInfo& i : kDtypes)
    if (i.dtype == d) return i;
  return kDtypes[0];
}

// A chunk of the packed basis: how many components, and its encoded bytes.
struct Chunk {
  uint64_t components = 0, bytes = 0;
  uint32_t checksum = 0;
};

// The order the packed mean and basis list the vertices in: depth first along the template's
// edges (from vertex 0, each vertex's neighbours by index), so that the codec's "previous vertex",
// from which it predicts, is almost always a neighbour on the mesh. Derived from the faces, which
// the file stores first: order[i] is the template index of the i-th vertex listed. Measured on
// the default models: 12 % fewer bytes than the template's own order (docs/model-format.md).
[[gnu::noinline]] std::vector<uint32_t> meshOrder(const std::vector<uint32_t>& faces, uint64_t v) {
  std::vector<std::vector<uint32_t>> neighbours(static_cast<std::size_t>(v));
  for (std::size_t t = 0; t + 2 < faces.size(); t += 3)
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = faces[t + e], b = faces[t + (e + 1) % 3];
      neighbours[a].push_back(b);
      neighbours[b].push_back(a);
    }
  for (auto& n : neighbours) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  std::vector<uint32_t> order;
  order.reserve(static_cast<std::size_t>(v));
  std::vector<char> seen(static_cast<std::size_t>(v), 0);
  std::vector<std::pair<uint32_t, std::size_t>> stack;  // vertex, next neighbour to try
  for (uint32_t root = 0; root < v; ++root) {
    if (seen[root]) continue;
    seen[root] = 1;
    order.push_back(root);
    stack.push_back({root, 0});
    while (!stack.empty()) {
      auto& [at, next] = stack.back();
      const std::vector<uint32_t>& n = neighbours[at];
      while (next < n.size() && seen[n[next]]) ++next;
      if (next == n.size()) {
        stack.pop_back();
        continue;
      }
      const uint32_t w = n[next++];
      seen[w] = 1;
      order.push_back(w);
      stack.push_back({w, 0});
    }
  }
  return order;
}

// The codec vertex of a basis chunk: its components' (x, y, z) int16, padded to 4 bytes.
uint64_t chunkStride(uint64_t components) { return (components * 6 + 3) & ~uint64_t{3}; }

// One array as written: its bytes and its table entry (`stride` > 0: the bytes are the vertex
// codec's, of vertices that size; `chunks`: the packed basis).
struct OutArray {
  std::string name;
  Dtype dtype;
  std::vector<uint64_t> shape;
  std::vector<uint8_t> bytes;
  uint64_t stride = 0;
  std::vector<Chunk> chunks;
  bool indexCodec = false;
};

template <typename T>
OutArray makeArray(const std::string& name, Dtype dtype, std::vector<uint64_t> shape,
                   const std::vector<T>& values) {
  OutArray a{name, dtype, std::move(shape), {}, 0, {}};
  a.bytes.resize(values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(a.bytes.data(), values.data(), a.bytes.size());
  return a;
}

std::vector<double> rowMajor(const Eigen::MatrixXd& m) {
  std::vector<double> out;
  out.reserve(static_cast<std::size_t>(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(m(r, c));
  return out;
}

std::string shapeText(const std::vector<uint64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// A table entry as read, with its place in the data section.
struct InArray {
  std::string name;
  Dtype dtype = Dtype::kF32;
  std::vector<uint64_t> shape;
  uint64_t count = 0, offset = 0, bytes = 0;
  uint32_t checksum = 0;
  uint64_t stride = 0;        // > 0: vertex-codec encoded, vertices of this many bytes
  bool indexCodec = false;    // index-codec encoded triangles (then stride is 0)
  std::vector<Chunk> chunks;  // the packed basis's chunks (then stride is 0)
  bool unchecked = false;     // no checksum of its own (a version-1 file's; a partial basis)
  bool encoded() const { return stride > 0 || indexCodec || !chunks.empty(); }
};

// Typed header access: a missing or mistyped field is a ModelFormat error naming it.
class Header {
 public:
  explicit Header(const ordered_json& obj, std::string where = "header")
      : obj_(obj), where_(std::move(where)) {}
  const ordered_json* find(const char* key) const {
    auto it = obj_.find(key);
    return it == obj_.end() ? nullptr : &*it;
  }
  Status count(const char* key, uint64_t& out, uint64_t max = kMaxCount) const {
    const ordered_json* j = find(key);
    if (!j) return missing(key);
    if (!j->is_number_unsigned() || j->get<uint64_t>() > max)
      return formatError(where_ + " field '" + key + "' must be an integer in [0, " +
                         std::to_string(max) + "]");
    out = j->get<uint64_t>();
    return Status::ok();
  }
  Status number(const char* key, double& out) const {
    const ordered_json* j = find(key);
    if (!j) return missing(key);
    if (!j->is_number() || !std::isfinite(j->get<double>()))
      return formatError(where_ + " field '" + key + "' must be a finite number");
    out = j->get<double>();
    return Status::ok();
  }
  Status string(const char* key, std::string& out) const {
    const ordered_json* j = find(key);
    if (!j) return missing(key);
    if (!j->is_string()) return formatError(where_ + " field '" + key + "' must be a string");
    out = j->get<std::string>();
    return Status::ok();
  }
  Status object(const char* key, const ordered_json*& out) const {
    out = find(key);
    if (!out) return missing(key);
    if (!out->is_object()) return formatError(where_ + " field '" + key + "' must be an object");
    return Status::ok();
  }
  Status array(const char* key, const ordered_json*& out) const {
    out = find(key);
    if (!out) return missing(key);
    if (!out->is_array()) return formatError(where_ + " field '" + key + "' must be an array");
    return Status::ok();
  }

 private:
  Status missing(const char* key) const {
    return formatError(where_ + " lacks the field '" + key + "'");
  }
  const ordered_json& obj_;
  std::string where_;
};

// An encoded array's "encoding" ({codec, stride}) or, for the packed basis, its "chunks"
// ([{components, bytes, fnv1a32}], consecutive components from the first, K in all).
Status parseEncoding(const ordered_json& entry, InArray& a) {
  const Header h(entry, "array '" + a.name + "'");
  if (h.find("encoding") && h.find("chunks"))
    return formatError("array '" + a.name + "' has both an encoding and chunks");
  if (h.find("encoding")) {
    const ordered_json* encoding = nullptr;
    BODYFIT_RETURN_IF_ERROR(h.object("encoding", encoding));
    const Header e(*encoding, "array '" + a.name + "' encoding");
    std::string codec;
    BODYFIT_RETURN_IF_ERROR(e.string("codec", codec));
    if (codec == kIndexCodec) {
      if (a.dtype != Dtype::kU32 || a.shape.size() != 2 || a.shape[1] != 3 || a.count == 0)
        return formatError("array '" + a.name + "' has codec '" + codec +
                           "', which codes u32 [T, 3] triangles only (T > 0)");
      a.indexCodec = true;
      return Status::ok();
    }
    if (codec != kVertexCodec)
      return formatError("array '" + a.name + "' has codec '" + codec + "', this build reads '" +
                         kVertexCodec + "' or '" + kIndexCodec + "'");
    BODYFIT_RETURN_IF_ERROR(e.count("stride", a.stride, 256));
    if (a.stride == 0 || a.stride % 4 != 0 || (a.count * info(a.dtype).size) % a.stride != 0)
      return formatError("array '" + a.name + "' encoding stride " + std::to_string(a.stride) +
                         " must be a multiple of 4 in [4, 256] that divides its " +
                         std::to_string(a.count * info(a.dtype).size) + " bytes");
    if (a.count == 0) return formatError("array '" + a.name + "' is encoded but empty");
  }
  if (!h.find("chunks")) return Status::ok();
  const ordered_json* chunks = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.array("chunks", chunks));
  if (a.shape.size() != 2 || a.dtype != Dtype::kI16)
    return formatError("array '" + a.name + "' has chunks but is not an i16 [K, 3V] basis");
  uint64_t components = 0, bytes = 0;
  for (const ordered_json& c : *chunks) {
    if (!c.is_object()) return formatError("a chunk of array '" + a.name + "' is not an object");
    const Header ch(c, "a chunk of array '" + a.name + "'");
    Chunk chunk;
    uint64_t checksum = 0;
    BODYFIT_RETURN_IF_ERROR(ch.count("components", chunk.components, 42));
    BODYFIT_RETURN_IF_ERROR(ch.count("bytes", chunk.bytes));
    BODYFIT_RETURN_IF_ERROR(ch.count("fnv1a32", checksum, std::numeric_limits<uint32_t>::max()));
    if (chunk.components == 0)
      return formatError("a chunk of array '" + a.name +
                         "' has field 'components' 0, allowed [1, 42]");
    chunk.checksum = static_cast<uint32_t>(checksum);
    components += chunk.components;
    bytes += chunk.bytes;
    a.chunks.push_back(chunk);
  }
  if (a.chunks.empty()) return formatError("array '" + a.name + "' has no chunks");
  if (components != a.shape[0] || bytes != a.bytes)
    return formatError("the chunks of array '" + a.name + "' hold " + std::to_string(components) +
                       " components in " + std::to_string(bytes) + " bytes; the array has " +
                       std::to_string(a.shape[0]) + " in " + std::to_string(a.bytes));
  if (a.shape[1] % 3 != 0)
    return formatError("array '" + a.name + "' rows must hold 3 values per vertex");
  return Status::ok();
}

// `truncated` tells a file too short for its table (reported before the checksum, as such) from
// other table errors (reported after it: they are usually corruption).
Status parseArrayTable(const ordered_json& table, std::size_t dataLimit, bool legacy,
                       std::vector<InArray>& out, bool& truncated) {
  uint64_t expectedOffset = 0;
  for (const ordered_json& e : table) {
    if (!e.is_object()) return formatError("an entry of the array table is not an object");
    InArray a;
    BODYFIT_RETURN_IF_ERROR(Header(e, "array entry").string("name", a.name));
    const Header h(e, "array '" + a.name + "'");
    std::string dtype;
    BODYFIT_RETURN_IF_ERROR(h.string("dtype", dtype));
    bool known = false;
    for (const DtypeInfo& i : kDtypes)
      if (dtype == i.name) a.dtype = i.dtype, known = true;
    if (!known) return formatError("array '" + a.name + "' has unknown dtype '" + dtype + "'");
    const ordered_json* shape = nullptr;
    BODYFIT_RETURN_IF_ERROR(h.array("shape", shape));
    if (shape->empty() || shape->size() > 4)
      return formatError("array '" + a.name + "' must have 1 to 4 dimensions");
    // Element count, bounded by what the data section can hold (an encoded array's by what its
    // encoding can expand to): no overflow, no huge allocation.
    const bool encoded = !legacy && (e.contains("encoding") || e.contains("chunks"));
    const uint64_t limit =
        (encoded ? kMaxExpansion * dataLimit + kMaxExpansionSlack : dataLimit) / info(a.dtype).size;
    a.count = 1;
    for (const ordered_json& d : *shape) {
      if (!d.is_number_unsigned())
        return formatError("array '" + a.name + "' shape must hold non-negative integers");
      const uint64_t n = d.get<uint64_t>();
      a.shape.push_back(n);
      if (n != 0 && a.count > limit / n)
        return truncated = true,
               formatError("array '" + a.name + "' of shape " + shapeText(a.shape) +
                           " is larger than the file (truncated?)");
      a.count *= n;
    }
    BODYFIT_RETURN_IF_ERROR(h.count("offset", a.offset, std::numeric_limits<uint64_t>::max()));
    BODYFIT_RETURN_IF_ERROR(h.count("bytes", a.bytes, std::numeric_limits<uint64_t>::max()));
    a.unchecked = legacy;
    if (!legacy) {
      uint64_t checksum = 0;
      BODYFIT_RETURN_IF_ERROR(h.count("fnv1a32", checksum, std::numeric_limits<uint32_t>::max()));
      a.checksum = static_cast<uint32_t>(checksum);
      BODYFIT_RETURN_IF_ERROR(parseEncoding(e, a));
    }
    if (!a.encoded() && a.bytes != a.count * info(a.dtype).size)
      return formatError("array '" + a.name + "': " + std::to_string(a.bytes) +
                         " bytes disagree with its shape " + shapeText(a.shape) + " of " + dtype);
    if (a.encoded() && a.count * info(a.dtype).size > kMaxExpansion * a.bytes + kMaxExpansionSlack)
      return formatError("array '" + a.name + "' of shape " + shapeText(a.shape) +
                         " cannot decode from " + std::to_string(a.bytes) + " encoded bytes");
    if (a.offset != expectedOffset)
      return formatError("array '" + a.name + "' at offset " + std::to_string(a.offset) +
                         ", expected " + std::to_string(expectedOffset));
    for (const InArray& b : out)
      if (b.name == a.name) return formatError("array '" + a.name + "' listed twice");
    expectedOffset = align4(a.offset + a.bytes);
    if (expectedOffset > dataLimit)
      return truncated = true,
             formatError("truncated: array '" + a.name + "' ends at data offset " +
                         std::to_string(a.offset + a.bytes) + " of " + std::to_string(dataLimit));
    out.push_back(std::move(a));
  }
  return Status::ok();
}

// Expected dtype and shape of every known array, given V, T, K, M and the basis dtype.
struct Expected {
  const char* name;
  Dtype dtype;
  std::vector<uint64_t> shape;
};

// Whether [data, data + bytes) has the checksum its table entry gives. The fuzz build skips the
// checksums so mutated inputs reach the checks after them (tests/fuzz/run_fuzz.sh).
bool checksumOk(const uint8_t* data, uint64_t bytes, uint32_t checksum) {
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
  (void)data, (void)bytes, (void)checksum;
  return true;
#else
  return fnv1a32(data, static_cast<std::size_t>(bytes)) == checksum;
#endif
}

// The stored bytes of an array, present and matching their checksum.
Result<const uint8_t*> storedBytes(const uint8_t* section, std::size_t sectionBytes,
                                   const InArray& a) {
  if (a.offset > sectionBytes || a.bytes > sectionBytes - a.offset)
    return formatError("truncated: array '" + a.name + "'");
  const uint8_t* bytes = section + a.offset;
  if (!a.unchecked && !checksumOk(bytes, a.bytes, a.checksum))
    return formatError("array '" + a.name + "' fails its checksum (corrupt bytes)");
  return bytes;
}

// Decodes vertex-codec bytes into exactly `size` bytes of `stride`-byte vertices.
Status decodeInto(uint8_t* dst, uint64_t size, uint64_t stride, const uint8_t* src,
                  uint64_t srcBytes, const std::string& what) {
  if (!codec::decodeVertexBuffer(dst, static_cast<std::size_t>(size / stride),
                                 static_cast<std::size_t>(stride), src,
                                 static_cast<std::size_t>(srcBytes)))
    return formatError(what + ": its encoded bytes do not decode (corrupt or not " + kVertexCodec +
                       ")");
  return Status::ok();
}

// An array's values, raw or decoded, from the data section.
template <typename T>
Status readAs(const uint8_t* section, std::size_t sectionBytes, const InArray& a,
              std::vector<T>& out) {
  BODYFIT_ASSIGN_OR_RETURN(const uint8_t* bytes, storedBytes(section, sectionBytes, a));
  if (!a.chunks.empty()) return formatError("array '" + a.name + "' may not have chunks");
  out.resize(static_cast<std::size_t>(a.count));
  if constexpr (std::is_same_v<T, uint32_t>)
    if (a.indexCodec) {
      if (!codec::decodeIndexBuffer(out.data(), out.size(), bytes, a.bytes))
        return formatError("array '" + a.name +
                           "': its encoded bytes do not decode (corrupt or not " + kIndexCodec +
                           ")");
      return Status::ok();
    }
  if (a.stride == 0) {
    if (a.count) std::memcpy(out.data(), bytes, static_cast<std::size_t>(a.count * sizeof(T)));
    return Status::ok();
  }
  return decodeInto(reinterpret_cast<uint8_t*>(out.data()), a.count * sizeof(T), a.stride, bytes,
                    a.bytes, "array '" + a.name + "'");
}

template <typename T>
[[gnu::noinline]] Status checkFinite(const std::vector<T>& v, const std::string& name) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      return formatError("array '" + name + "' holds a non-finite value (NaN or inf) at element " +
                         std::to_string(i));
  return Status::ok();
}

// Undoes the index codec's corner rotations (triangleRotations).
Status unrotateTriangles(const std::vector<uint8_t>& rotations, std::vector<uint32_t>& faces) {
  for (std::size_t t = 0; t < rotations.size(); ++t) {
    const uint8_t r = rotations[t];
    if (r > 2)
      return formatError("array 'faces_rotation' holds " + std::to_string(r) + " at element " +
                         std::to_string(t) + ", allowed 0, 1 or 2");
    std::rotate(faces.begin() + static_cast<std::ptrdiff_t>(3 * t),
                faces.begin() + static_cast<std::ptrdiff_t>(3 * t + r),
                faces.begin() + static_cast<std::ptrdiff_t>(3 * t + 3));
  }
  return Status::ok();
}

[[gnu::noinline]] Status checkFaces(const std::vector<uint32_t>& faces, uint64_t v) {
  for (std::size_t i = 0; i < faces.size(); ++i)
    if (faces[i] >= v)
      return formatError("array 'faces' has vertex index " + std::to_string(faces[i]) +
                         " at element " + std::to_string(i) +
                         ", not below V = " + std::to_string(v));
  return Status::ok();
}

[[gnu::noinline]] Eigen::VectorXd toDouble(const std::vector<float>& v) {
  return Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(v.size()))
      .cast<double>();
}

/** A row-major f64 array of the file as a rows × cols matrix; its values must be finite. */
[[gnu::noinline]] Status readF64Matrix(const uint8_t* section, std::size_t sectionBytes,
                                       const InArray& a, uint64_t rows, uint64_t cols,
                                       Eigen::MatrixXd& out) {
  std::vector<double> values;
  BODYFIT_RETURN_IF_ERROR(readAs(section, sectionBytes, a, values));
  BODYFIT_RETURN_IF_ERROR(checkFinite(values, a.name));
  out.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (uint64_t r = 0; r < rows; ++r)
    for (uint64_t c = 0; c < cols; ++c)
      out(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = values[r * cols + c];
  return Status::ok();
}

// ---------------------------------------------------------------- fromBytes, step by step

// The file as far as fromBytes reads it before the fields: the header JSON, its array table, and
// the data section the table points into.
struct FileLayout {
  uint32_t version = kShapeModelVersion;
  ordered_json header;
  std::vector<InArray> arrays;
  const uint8_t* data = nullptr;  // the data section
  std::size_t dataBytes = 0;
};

// The header text: what the table is parsed from. `truncated` as parseArrayTable sets it.
Status parseHeader(const std::string& text, std::size_t dataLimit, FileLayout& out,
                   bool& truncated) {
  const bool legacy = out.version == kLegacyVersion;
  if (jsonDepth(text) > kMaxHeaderDepth) return formatError("header JSON nests too deep");
  out.header = ordered_json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (out.header.is_discarded() || !out.header.is_object())
    return formatError("header is not a JSON object");
  const ordered_json* table = nullptr;
  BODYFIT_RETURN_IF_ERROR(Header(out.header).array("arrays", table));
  return parseArrayTable(*table, dataLimit, legacy, out.arrays, truncated);
}

// The envelope, the header and its array table. They are parsed before the checksum is checked,
// so that a short file is reported as truncated; any other header error waits for the checksum,
// because a flipped byte is best reported as corruption.
Result<FileLayout> readLayout(const uint8_t* data, std::size_t size) {
  io::ContainerFormat format = kFormat;
  uint32_t version = 0;
  if (data != nullptr && size >= io::kEnvelopeBytes) std::memcpy(&version, data + 8, 4);
  if (version == kLegacyVersion) format.version = kLegacyVersion;
  BODYFIT_ASSIGN_OR_RETURN(io::ByteReader r, io::openContainer(data, size, format));
  uint32_t headerBytes = 0;
  std::string text;
  if (!r.get(headerBytes))
    return formatError("truncated (" + std::to_string(size) + " bytes, not even a file header)");
  if (!r.getString(headerBytes, text))
    return formatError("truncated: the header needs " + std::to_string(headerBytes) +
                       " bytes, the file has " + std::to_string(r.remaining()));
  if (!r.alignTo4()) return formatError("truncated after the header");
  const std::size_t headerEnd = r.position();
  uint32_t headerChecksum = 0;
  if (version != kLegacyVersion) {
    if (!r.get(headerChecksum)) return formatError("truncated after the header");
    if (!checksumOk(data, headerEnd, headerChecksum))
      return formatError("header checksum mismatch (corrupt bytes)");
  }
  FileLayout layout;
  layout.version = format.version;
  layout.data = data + r.position();
  layout.dataBytes = r.remaining();
  bool truncated = false;
  const Status headerStatus = parseHeader(text, layout.dataBytes, layout, truncated);
  if (truncated) return headerStatus;
  if (headerStatus.isOk()) {
    std::size_t dataEnd = 0;
    for (const InArray& a : layout.arrays)
      dataEnd = align4(static_cast<std::size_t>(a.offset + a.bytes));
    if (dataEnd < layout.dataBytes)
      return formatError(std::to_string(layout.dataBytes - dataEnd) +
                         " unexpected bytes after the arrays");
  }
#ifndef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
  // The fuzz build skips this so mutated inputs reach the checks below (tests/fuzz/run_fuzz.sh).
  if (!io::checksumMatches(data, size)) return formatError("checksum mismatch (corrupt bytes)");
#endif
  BODYFIT_RETURN_IF_ERROR(headerStatus);
  return layout;
}

// The sizes the header gives: V, T, K and M (and the rig's J bones and taps, 0 without a rig).
struct Dimensions {
  uint64_t v = 0, t = 0, k = 0, m = 0, bones = 0, taps = 0;
  std::string text() const {
    return "V = " + std::to_string(v) + ", T = " + std::to_string(t) +
           ", K = " + std::to_string(k) + ", M = " + std::to_string(m);
  }
};

// format, units, template, components, training bodies and density.
Status readHeaderCounts(const Header& h, Dimensions& d, ShapeModel::Parts& p) {
  std::string format, units;
  BODYFIT_RETURN_IF_ERROR(h.string("format", format));
  if (format != kFormatName) return formatError("header format is '" + format + "'");
  BODYFIT_RETURN_IF_ERROR(h.string("units", units));
  if (units != "mm") return formatError("units are '" + units + "', this build reads mm");
  const ordered_json* tmpl = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.object("template", tmpl));
  uint64_t n = 0;
  BODYFIT_RETURN_IF_ERROR(Header(*tmpl, "template").count("vertices", d.v));
  BODYFIT_RETURN_IF_ERROR(Header(*tmpl, "template").count("triangles", d.t));
  BODYFIT_RETURN_IF_ERROR(h.count("components", d.k));
  BODYFIT_RETURN_IF_ERROR(h.count("training_bodies", n, std::numeric_limits<uint32_t>::max()));
  p.vertexCount = static_cast<uint32_t>(d.v);
  p.trainingBodies = static_cast<uint32_t>(n);
  return h.number("density_kg_m3", p.densityKgPerM3);
}

Status readMeasurementNames(const Header& h, std::vector<std::string>& out) {
  const ordered_json* names = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.array("measurement_names", names));
  for (const ordered_json& name : *names) {
    if (!name.is_string()) return formatError("measurement_names must hold strings");
    out.push_back(name.get<std::string>());
  }
  return Status::ok();
}

Status readExplainedVariance(const Header& h, uint64_t k, Eigen::VectorXd& out) {
  const ordered_json* explained = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.array("explained_variance", explained));
  if (explained->size() != k)
    return formatError("explained_variance has " + std::to_string(explained->size()) +
                       " entries for K = " + std::to_string(k) + " components");
  out.resize(static_cast<Eigen::Index>(k));
  for (std::size_t i = 0; i < k; ++i) {
    const ordered_json& e = (*explained)[i];
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      return formatError("explained_variance must hold finite numbers");
    out[static_cast<Eigen::Index>(i)] = e.get<double>();
  }
  return Status::ok();
}

Status readTestSplit(const Header& h, ShapeModel::Parts& p) {
  const ordered_json *split = nullptr, *indices = nullptr, *ids = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.object("test_split", split));
  BODYFIT_RETURN_IF_ERROR(Header(*split, "test_split").array("indices", indices));
  BODYFIT_RETURN_IF_ERROR(Header(*split, "test_split").array("ids", ids));
  for (const ordered_json& i : *indices) {
    if (!i.is_number_unsigned() || i.get<uint64_t>() > std::numeric_limits<uint32_t>::max())
      return formatError("test_split.indices must hold body indices");
    p.testIndices.push_back(i.get<uint32_t>());
  }
  for (const ordered_json& i : *ids) {
    if (!i.is_string()) return formatError("test_split.ids must hold strings");
    p.testIds.push_back(i.get<std::string>());
  }
  return Status::ok();
}

// The optional "rig" header object: bone names, parents and the regressor's taps per joint.
Status readRigHeader(const Header& h, Dimensions& d, ShapeModel::Parts& p) {
  const ordered_json* rigJson = h.find("rig");
  if (!rigJson) return Status::ok();
  if (!rigJson->is_object()) return formatError("header field 'rig' must be an object");
  const Header r(*rigJson, "rig");
  uint64_t version = 0, taps = 0;
  BODYFIT_RETURN_IF_ERROR(r.count("version", version));
  if (version != kRigVersion)
    return Status(ErrorCode::kModelVersion, "shape model: rig version " + std::to_string(version) +
                                                ", this build reads " +
                                                std::to_string(kRigVersion));
  BODYFIT_RETURN_IF_ERROR(r.count("taps", taps, 1u << 16));
  const ordered_json *bones = nullptr, *parents = nullptr;
  BODYFIT_RETURN_IF_ERROR(r.array("bones", bones));
  BODYFIT_RETURN_IF_ERROR(r.array("parents", parents));
  if (bones->empty() || bones->size() > 255 || parents->size() != bones->size())
    return formatError("rig must list 1 to 255 bones and one parent per bone");
  Rig rig;
  rig.taps = static_cast<uint32_t>(taps);
  for (std::size_t b = 0; b < bones->size(); ++b) {
    const ordered_json &name = (*bones)[b], &parent = (*parents)[b];
    if (!name.is_string()) return formatError("rig bones must be strings");
    if (!parent.is_number_integer() || parent.get<int64_t>() < -1 || parent.get<int64_t>() > 255)
      return formatError("rig parents must be integers in [-1, 255]");
    rig.boneNames.push_back(name.get<std::string>());
    rig.parents.push_back(static_cast<int32_t>(parent.get<int64_t>()));
  }
  d.bones = bones->size();
  d.taps = taps;
  p.rig = std::move(rig);
  return Status::ok();
}

// Every header field but the definitions (read once the arrays are known to fit them).
Status readHeaderFields(const Header& h, Dimensions& d, std::vector<std::string>& names,
                        ShapeModel::Parts& p) {
  BODYFIT_RETURN_IF_ERROR(readHeaderCounts(h, d, p));
  BODYFIT_RETURN_IF_ERROR(readMeasurementNames(h, names));
  d.m = names.size();
  BODYFIT_RETURN_IF_ERROR(readExplainedVariance(h, d.k, p.explainedVariance));
  const ordered_json* regression = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.object("regression", regression));
  BODYFIT_RETURN_IF_ERROR(Header(*regression, "regression").number("ridge_lambda", p.ridgeLambda));
  BODYFIT_RETURN_IF_ERROR(readTestSplit(h, p));
  const ordered_json* provenance = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.object("provenance", provenance));
  p.provenanceJson = dumpSafe(*provenance);
  return readRigHeader(h, d, p);
}

const InArray* findArray(const std::vector<InArray>& arrays, const char* name) {
  for (const InArray& a : arrays)
    if (a.name == name) return &a;
  return nullptr;
}

// The basis's storage, as its table entry shows it.
Result<BasisStorage> storageOf(const InArray& basis) {
  if (basis.dtype == Dtype::kF32 && !basis.encoded()) return BasisStorage::kFloat32;
  if (basis.dtype == Dtype::kI16 && !basis.encoded()) return BasisStorage::kInt16;
  if (basis.dtype == Dtype::kI16 && !basis.chunks.empty()) return BasisStorage::kPacked;
  return formatError("array 'basis' has dtype " + std::string(info(basis.dtype).name) +
                     (basis.encoded() ? " encoded without chunks" : "") +
                     ", expected f32, i16 or i16 in chunks");
}

// Every array present, of the dtype and shape V, T, K, M imply, and no other; the basis may be
// f32, i16 (then with its scales) or packed (i16 in chunks, with its scales and an i32 mean).
Result<const InArray*> checkArrays(const std::vector<InArray>& arrays, const Dimensions& d) {
  const InArray* basis = findArray(arrays, "basis");
  if (!basis) return formatError("array 'basis' is missing");
  BODYFIT_ASSIGN_OR_RETURN(const BasisStorage storage, storageOf(*basis));
  const uint64_t v = d.v, t = d.t, k = d.k, m = d.m;
  const Dtype meanDtype = storage == BasisStorage::kPacked ? Dtype::kI32 : Dtype::kF32;
  std::vector<Expected> expected = {
      {"faces", Dtype::kU32, {t, 3}},          {"mean", meanDtype, {v, 3}},
      {"basis", basis->dtype, {k, 3 * v}},     {"variances", Dtype::kF64, {k}},
      {"joint_mean", Dtype::kF64, {k + m}},    {"joint_covariance", Dtype::kF64, {k + m, k + m}},
      {"regression", Dtype::kF64, {k, m + 1}},
  };
  if (storage != BasisStorage::kFloat32) expected.push_back({"basis_scale", Dtype::kF32, {k}});
  if (const InArray* faces = findArray(arrays, "faces"); faces && faces->indexCodec)
    expected.push_back({"faces_rotation", Dtype::kU8, {t}});
  if (d.bones > 0)
    expected.insert(expected.end(), {{"rig_tap_vertices", Dtype::kU32, {d.bones, d.taps}},
                                     {"rig_tap_weights", Dtype::kF32, {d.bones, d.taps}},
                                     {"rig_skin_joints", Dtype::kU8, {v, kSkinInfluences}},
                                     {"rig_skin_weights", Dtype::kU8, {v, kSkinInfluences}}});
  for (const InArray& a : arrays) {
    bool knownName = false;
    for (const Expected& e : expected) knownName |= a.name == e.name;
    if (!knownName) return formatError("unknown array '" + a.name + "'");
  }
  for (const Expected& e : expected) {
    const InArray* a = findArray(arrays, e.name);
    if (!a) return formatError("array '" + std::string(e.name) + "' is missing");
    if (a->dtype != e.dtype)
      return formatError("array '" + a->name + "' has dtype " + info(a->dtype).name +
                         ", expected " + info(e.dtype).name);
    if (a->shape != e.shape)
      return formatError("array '" + a->name + "' has shape " + shapeText(a->shape) +
                         ", expected " + shapeText(e.shape) + " (" + d.text() + ")");
  }
  return basis;
}

// The definitions' header object, checked against V before it is parsed, so hostile vertex
// counts in it cannot make the parser allocate more than the file could describe.
Result<const ordered_json*> definitionsFor(const Header& h, uint64_t v) {
  const ordered_json* definitions = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.object("definitions", definitions));
  uint64_t definitionVertices = 0;
  BODYFIT_RETURN_IF_ERROR(
      Header(*definitions, "definitions").count("vertex_count", definitionVertices));
  if (definitionVertices != v)
    return formatError("the measurement definitions are for " + std::to_string(definitionVertices) +
                       " vertices, the template has " + std::to_string(v));
  return definitions;
}

// The packed basis: each chunk decoded and spread into its columns of A (values × scales).
[[gnu::noinline]] Status readPackedBasis(const FileLayout& layout, const InArray& a, uint64_t v,
                                         const std::vector<uint32_t>& order,
                                         const packing::BasisPredictor& predictor,
                                         const std::vector<float>& scales, Eigen::MatrixXd& out) {
  BODYFIT_ASSIGN_OR_RETURN(const uint8_t* bytes, storedBytes(layout.data, layout.dataBytes, a));
  out.resize(static_cast<Eigen::Index>(3 * v), static_cast<Eigen::Index>(a.shape[0]));
  std::vector<int16_t> decoded;
  Eigen::Index column = 0;
  for (std::size_t i = 0; i < a.chunks.size(); ++i) {
    const Chunk& chunk = a.chunks[i];
    const std::string what = "chunk " + std::to_string(i) + " of array 'basis'";
    if (!checksumOk(bytes, chunk.bytes, chunk.checksum))
      return formatError(what + " fails its checksum (corrupt bytes)");
    const uint64_t stride = chunkStride(chunk.components);
    decoded.resize(static_cast<std::size_t>(v * stride / 2));
    BODYFIT_RETURN_IF_ERROR(decodeInto(reinterpret_cast<uint8_t*>(decoded.data()), v * stride,
                                       stride, bytes, chunk.bytes, what));
    const std::size_t perVertex = static_cast<std::size_t>(stride / 2);
    if (!packing::fromStoredForm(predictor, decoded, perVertex))
      return formatError(what + " does not hold " + std::to_string(v) + " vertices");
    for (uint64_t c = 0; c < chunk.components; ++c, ++column) {
      const double scale = static_cast<double>(scales[static_cast<std::size_t>(column)]);
      double* col = out.col(column).data();
      const int16_t* in = decoded.data() + 3 * c;
      for (uint64_t i = 0; i < v; ++i, in += perVertex)
        for (int xyz = 0; xyz < 3; ++xyz)
          col[3 * std::size_t{order[i]} + xyz] = static_cast<double>(in[xyz]) * scale;
    }
    bytes += chunk.bytes;
  }
  return Status::ok();
}

// faces and mean, checked; the f32 or packed basis (an i16 basis is dequantised by the caller,
// with the scales read here into `basisScale`); the f64 arrays.
Status readArrays(const FileLayout& layout, const InArray& basis, const Dimensions& d,
                  ShapeModel::Parts& p, std::vector<float>& basisScale) {
  const uint8_t* section = layout.data;
  const std::size_t sectionBytes = layout.dataBytes;
  auto array = [&](const char* name) -> const InArray& { return *findArray(layout.arrays, name); };
  BODYFIT_ASSIGN_OR_RETURN(p.basisStorage, storageOf(basis));
  BODYFIT_RETURN_IF_ERROR(readAs(section, sectionBytes, array("faces"), p.faces));
  if (array("faces").indexCodec) {
    std::vector<uint8_t> rotations;
    BODYFIT_RETURN_IF_ERROR(readAs(section, sectionBytes, array("faces_rotation"), rotations));
    BODYFIT_RETURN_IF_ERROR(unrotateTriangles(rotations, p.faces));
  }
  BODYFIT_RETURN_IF_ERROR(checkFaces(p.faces, d.v));
  std::vector<uint32_t> order;
  if (p.basisStorage == BasisStorage::kPacked) {
    order = meshOrder(p.faces, d.v);
    if (order.size() != d.v) return formatError("the faces do not give every vertex an order");
    std::vector<int32_t> mean;
    BODYFIT_RETURN_IF_ERROR(readAs(section, sectionBytes, array("mean"), mean));
    p.mean.resize(static_cast<Eigen::Index>(mean.size()));
    for (uint64_t i = 0; i < d.v; ++i)
      for (int xyz = 0; xyz < 3; ++xyz)
        p.mean[static_cast<Eigen::Index>(3 * std::size_t{order[i]} + xyz)] =
            mean[3 * i + xyz] * kPackedMeanStepMm;
  } else {
    std::vector<float> mean;
    BODYFIT_RETURN_IF_ERROR(readAs(section, sectionBytes, array("mean"), mean));
    BODYFIT_RETURN_IF_ERROR(checkFinite(mean, "mean"));
    p.mean = toDouble(mean);
  }
  if (p.basisStorage == BasisStorage::kFloat32) {
    std::vector<float> values;
    BODYFIT_RETURN_IF_ERROR(readAs(section, sectionBytes, basis, values));
    BODYFIT_RETURN_IF_ERROR(checkFinite(values, "basis"));
    p.basis = Eigen::Map<const Eigen::MatrixXf>(values.data(), static_cast<Eigen::Index>(3 * d.v),
                                                static_cast<Eigen::Index>(d.k))
                  .cast<double>();
  } else {
    BODYFIT_RETURN_IF_ERROR(readAs(section, sectionBytes, array("basis_scale"), basisScale));
    BODYFIT_RETURN_IF_ERROR(checkFinite(basisScale, "basis_scale"));
    for (float s : basisScale)
      if (!(s > 0)) return formatError("array 'basis_scale' must be positive");
    if (p.basisStorage == BasisStorage::kPacked)
      BODYFIT_RETURN_IF_ERROR(readPackedBasis(layout, basis, d.v, order,
                                              packing::makeBasisPredictor(p.faces, order),
                                              basisScale, p.basis));
    else
      BODYFIT_RETURN_IF_ERROR(storedBytes(section, sectionBytes, basis).status());
  }
  const uint64_t k = d.k, m = d.m;
  Eigen::MatrixXd variances, jointMean;
  BODYFIT_RETURN_IF_ERROR(
      readF64Matrix(section, sectionBytes, array("variances"), k, 1, variances));
  BODYFIT_RETURN_IF_ERROR(
      readF64Matrix(section, sectionBytes, array("joint_mean"), k + m, 1, jointMean));
  BODYFIT_RETURN_IF_ERROR(readF64Matrix(section, sectionBytes, array("joint_covariance"), k + m,
                                        k + m, p.jointCovariance));
  BODYFIT_RETURN_IF_ERROR(
      readF64Matrix(section, sectionBytes, array("regression"), k, m + 1, p.regression));
  p.variances = variances.col(0);
  p.jointMean = jointMean.col(0);
  if (p.rig) {  // its consistency is checked with the whole model's (rigInconsistency)
    BODYFIT_RETURN_IF_ERROR(
        readAs(section, sectionBytes, array("rig_tap_vertices"), p.rig->tapVertices));
    BODYFIT_RETURN_IF_ERROR(
        readAs(section, sectionBytes, array("rig_tap_weights"), p.rig->tapWeights));
    BODYFIT_RETURN_IF_ERROR(
        readAs(section, sectionBytes, array("rig_skin_joints"), p.rig->skinJoints));
    BODYFIT_RETURN_IF_ERROR(
        readAs(section, sectionBytes, array("rig_skin_weights"), p.rig->skinWeights));
  }
  return Status::ok();
}

// The packed file's quantisation steps: the mean's must be this build's (so that loading and
// writing again give the same bytes); the basis's is a record (the scales dequantise).
Status readPacking(const Header& h, ShapeModel::Parts& p) {
  const ordered_json* packing = nullptr;
  BODYFIT_RETURN_IF_ERROR(h.object("packing", packing));
  const Header ph(*packing, "packing");
  double meanStep = 0;
  BODYFIT_RETURN_IF_ERROR(ph.number("mean_step_mm", meanStep));
  if (meanStep != kPackedMeanStepMm)
    return formatError("packing field 'mean_step_mm' is " + std::to_string(meanStep) +
                       ", this build reads " + std::to_string(kPackedMeanStepMm));
  BODYFIT_RETURN_IF_ERROR(ph.number("basis_step_mm_per_sd", p.packedStepMm));
  std::string order;
  BODYFIT_RETURN_IF_ERROR(ph.string("vertex_order", order));
  if (order != "depth-first")
    return formatError("packing field 'vertex_order' is '" + order +
                       "', this build reads 'depth-first'");
  std::string prediction;
  BODYFIT_RETURN_IF_ERROR(ph.string("basis_prediction", prediction));
  if (prediction != kBasisPrediction)
    return formatError("packing field 'basis_prediction' is '" + prediction +
                       "', this build reads '" + kBasisPrediction + "'");
  if (!(p.packedStepMm > 0))
    return formatError("packing field 'basis_step_mm_per_sd' must be positive");
  return Status::ok();
}

// The definitions, which must name the measurements measurement_names lists, in its order.
Status readDefinitions(const ordered_json& definitions, const std::vector<std::string>& names,
                       ShapeModel::Parts& p) {
  auto set = MeasurementSet::fromJson(dumpSafe(definitions));
  if (!set.isOk()) return Status(set.status().code(), "shape model: " + set.status().message());
  p.definitions = std::move(set).value();
  std::vector<std::string> defined;
  for (const MeasurementDefinition& d : p.definitions.measurements) defined.push_back(d.name);
  if (names != defined) return formatError("measurement_names disagree with the definitions");
  return Status::ok();
}

}  // namespace

namespace {

// An array's values as the vertex codec's encoding of `stride`-byte vertices.
template <typename T>
OutArray encodedArray(const std::string& name, Dtype dtype, std::vector<uint64_t> shape,
                      const std::vector<T>& values, uint64_t stride) {
  OutArray a{name, dtype, std::move(shape), {}, stride, {}};
  a.bytes = codec::encodeVertexBuffer(reinterpret_cast<const uint8_t*>(values.data()),
                                      values.size() * sizeof(T) / stride, stride);
  return a;
}

// The index codec keeps the triangles' order and winding but may rotate a triangle's corners
// ((a, b, c) → (b, c, a)), and the template's corner order matters (measurement paths name points
// by triangle and barycentric coordinates). So the file stores, per triangle, how far to rotate
// the decoded corners back: 0, 1 or 2.
std::vector<uint8_t> triangleRotations(const std::vector<uint32_t>& faces,
                                       const std::vector<uint8_t>& encoded) {
  std::vector<uint32_t> decoded(faces.size());
  codec::decodeIndexBuffer(decoded.data(), decoded.size(), encoded.data(), encoded.size());
  std::vector<uint8_t> out(faces.size() / 3, 0);
  for (std::size_t t = 0; t < out.size(); ++t)
    for (uint8_t r = 0; r < 3; ++r)
      if (decoded[3 * t + r] == faces[3 * t]) out[t] = r;
  return out;
}

// A rig's taps with each joint's in ascending vertex order (its weights alongside): the same
// regressor, and ascending indices are what the vertex codec's deltas code in a few bits.
struct SortedTaps {
  std::vector<uint32_t> vertices;
  std::vector<float> weights;
};
SortedTaps sortTaps(const Rig& rig) {
  SortedTaps out{rig.tapVertices, rig.tapWeights};
  const std::size_t taps = rig.taps;
  std::vector<std::size_t> order(taps);
  for (std::size_t joint = 0; joint < rig.boneCount(); ++joint) {
    const std::size_t first = joint * taps;
    std::iota(order.begin(), order.end(), first);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return rig.tapVertices[a] < rig.tapVertices[b];
    });
    for (std::size_t k = 0; k < taps; ++k) {
      out.vertices[first + k] = rig.tapVertices[order[k]];
      out.weights[first + k] = rig.tapWeights[order[k]];
    }
  }
  return out;
}

// The packed basis: K × 3V int16 (column k contiguous) in chunks of kChunkComponents components,
// each the codec's encoding of V vertices holding its components' (x, y, z).
OutArray packedBasis(const std::vector<int16_t>& q, uint64_t v, uint64_t k,
                     const std::vector<uint32_t>& order, const packing::BasisPredictor& predictor) {
  OutArray a{"basis", Dtype::kI16, {k, 3 * v}, {}, 0, {}};
  for (uint64_t first = 0; first < k; first += kChunkComponents) {
    const uint64_t n = std::min(kChunkComponents, k - first), stride = chunkStride(n);
    std::vector<int16_t> vertices(static_cast<std::size_t>(v * stride / 2), 0);
    for (uint64_t i = 0; i < v; ++i)
      for (uint64_t c = 0; c < n; ++c)
        for (uint64_t xyz = 0; xyz < 3; ++xyz)
          vertices[i * stride / 2 + 3 * c + xyz] = q[(first + c) * 3 * v + 3 * order[i] + xyz];
    packing::toStoredForm(predictor, vertices, static_cast<std::size_t>(stride / 2));
    const std::vector<uint8_t> bytes =
        codec::encodeVertexBuffer(reinterpret_cast<const uint8_t*>(vertices.data()),
                                  static_cast<std::size_t>(v), static_cast<std::size_t>(stride));
    a.chunks.push_back({n, bytes.size(), fnv1a32(bytes.data(), bytes.size())});
    a.bytes.insert(a.bytes.end(), bytes.begin(), bytes.end());
  }
  return a;
}

}  // namespace

std::vector<uint8_t> ShapeModel::toBytes() const {
  const Parts& p = parts_;
  const uint64_t v = p.vertexCount, t = p.faces.size() / 3, k = components(),
                 m = measurementCount();
  // Without an encoder (the wasm build) a packed model is written as int16: its mean, multiples
  // of 2^-10 mm below 2^14 mm, is exact in float32.
  BasisStorage storage = p.basisStorage;
  if (storage == BasisStorage::kPacked && !codec::canEncodeVertexBuffer())
    storage = BasisStorage::kInt16;
  ordered_json h;
  h["format"] = kFormatName;
  h["units"] = "mm";
  h["template"] = {{"vertices", v}, {"triangles", t}};
  h["components"] = k;
  h["training_bodies"] = p.trainingBodies;
  h["density_kg_m3"] = p.densityKgPerM3;
  h["explained_variance"] =
      std::vector<double>(p.explainedVariance.data(), p.explainedVariance.data() + k);
  h["measurement_names"] = measurementNames();
  h["definitions"] = ordered_json::parse(p.definitions.toJson(), nullptr, false);
  h["regression"] = {{"ridge_lambda", p.ridgeLambda}, {"standardised", true}};
  h["test_split"] = {{"indices", p.testIndices}, {"ids", p.testIds}};
  h["provenance"] = ordered_json::parse(p.provenanceJson, nullptr, false);
  if (storage == BasisStorage::kPacked)
    h["packing"] = {{"mean_step_mm", kPackedMeanStepMm},
                    {"basis_step_mm_per_sd", p.packedStepMm},
                    {"vertex_order", "depth-first"},
                    {"basis_prediction", kBasisPrediction}};
  if (p.rig)
    h["rig"] = {{"version", kRigVersion},
                {"bones", p.rig->boneNames},
                {"parents", p.rig->parents},
                {"taps", p.rig->taps}};

  // Small and needed first, the basis last with its leading components first (model.h).
  std::vector<OutArray> arrays;
  std::vector<uint32_t> order;  // packed: the vertices' order in the mean and the basis
  if (storage == BasisStorage::kPacked) {
    OutArray faces{"faces", Dtype::kU32, {t, 3}, {}, 0, {}, true};
    faces.bytes = codec::encodeIndexBuffer(p.faces.data(), p.faces.size(), v);
    const std::vector<uint8_t> rotations = triangleRotations(p.faces, faces.bytes);
    arrays.push_back(std::move(faces));
    arrays.push_back(makeArray("faces_rotation", Dtype::kU8, {t}, rotations));
    order = meshOrder(p.faces, v);
    std::vector<int32_t> mean(static_cast<std::size_t>(p.mean.size()));
    for (uint64_t i = 0; i < v; ++i)
      for (int xyz = 0; xyz < 3; ++xyz)
        mean[3 * i + xyz] = static_cast<int32_t>(
            std::lround(p.mean[static_cast<Eigen::Index>(3 * std::size_t{order[i]} + xyz)] /
                        kPackedMeanStepMm));
    arrays.push_back(encodedArray("mean", Dtype::kI32, {v, 3}, mean, 12));
  } else {
    arrays.push_back(makeArray("faces", Dtype::kU32, {t, 3}, p.faces));
    std::vector<float> mean(p.mean.data(), p.mean.data() + p.mean.size());
    arrays.push_back(makeArray("mean", Dtype::kF32, {v, 3}, mean));
  }
  arrays.push_back(makeArray("variances", Dtype::kF64, {k},
                             std::vector<double>(p.variances.data(), p.variances.data() + k)));
  arrays.push_back(makeArray("joint_mean", Dtype::kF64, {k + m},
                             std::vector<double>(p.jointMean.data(), p.jointMean.data() + k + m)));
  arrays.push_back(
      makeArray("joint_covariance", Dtype::kF64, {k + m, k + m}, rowMajor(p.jointCovariance)));
  arrays.push_back(makeArray("regression", Dtype::kF64, {k, m + 1}, rowMajor(p.regression)));
  if (const Rig* rig = p.rig ? &*p.rig : nullptr) {  // before the basis: a first body can pose
    const uint64_t j = rig->boneCount(), taps = rig->taps;
    if (storage == BasisStorage::kPacked) {
      const SortedTaps sorted = sortTaps(*rig);
      arrays.push_back(
          encodedArray("rig_tap_vertices", Dtype::kU32, {j, taps}, sorted.vertices, 4));
      arrays.push_back(makeArray("rig_tap_weights", Dtype::kF32, {j, taps}, sorted.weights));
    } else {
      arrays.push_back(makeArray("rig_tap_vertices", Dtype::kU32, {j, taps}, rig->tapVertices));
      arrays.push_back(makeArray("rig_tap_weights", Dtype::kF32, {j, taps}, rig->tapWeights));
    }
    const std::vector<uint64_t> skinShape = {v, kSkinInfluences};
    for (const auto& [name, values] : {std::pair{"rig_skin_joints", &rig->skinJoints},
                                       std::pair{"rig_skin_weights", &rig->skinWeights}})
      arrays.push_back(storage == BasisStorage::kPacked
                           ? encodedArray(name, Dtype::kU8, skinShape, *values, kSkinInfluences)
                           : makeArray(name, Dtype::kU8, skinShape, *values));
  }
  if (storage == BasisStorage::kFloat32) {
    const Eigen::MatrixXf basis = p.basis.cast<float>();  // column-major: direction k contiguous
    arrays.push_back(makeArray("basis", Dtype::kF32, {k, 3 * v},
                               std::vector<float>(basis.data(), basis.data() + basis.size())));
  } else {
    arrays.push_back(makeArray("basis_scale", Dtype::kF32, {k}, basisScale_));
    if (storage == BasisStorage::kPacked)
      arrays.push_back(
          packedBasis(quantisedBasis(), v, k, order, packing::makeBasisPredictor(p.faces, order)));
    else
      arrays.push_back(makeArray("basis", Dtype::kI16, {k, 3 * v}, quantisedBasis()));
  }

  ordered_json table = ordered_json::array();
  std::size_t offset = 0;
  for (const OutArray& a : arrays) {
    ordered_json entry = {
        {"name", a.name},          {"dtype", info(a.dtype).name},
        {"shape", a.shape},        {"offset", offset},
        {"bytes", a.bytes.size()}, {"fnv1a32", fnv1a32(a.bytes.data(), a.bytes.size())}};
    if (a.stride > 0) entry["encoding"] = {{"codec", kVertexCodec}, {"stride", a.stride}};
    if (a.indexCodec) entry["encoding"] = {{"codec", kIndexCodec}};
    if (!a.chunks.empty()) {
      entry["chunks"] = ordered_json::array();
      for (const Chunk& c : a.chunks)
        entry["chunks"].push_back(
            {{"components", c.components}, {"bytes", c.bytes}, {"fnv1a32", c.checksum}});
    }
    table.push_back(entry);
    offset = align4(offset + a.bytes.size());
  }
  h["arrays"] = table;
  const std::string text = dumpSafe(h);

  io::ByteWriter w;
  w.putMagicAndVersion(kFormat);
  w.put(static_cast<uint32_t>(text.size()));
  w.putBytes(text.data(), text.size());
  w.alignTo4();
  w.put(fnv1a32(w.bytes().data(), w.size()));
  for (const OutArray& a : arrays) {
    w.putArray(a.bytes);
    w.alignTo4();
  }
  return w.finishWithChecksum();
}

namespace {

// What a file's header and array table say, checked: its dimensions, measurement names, the
// parts the header holds, the basis's table entry and the definitions (parsed once the arrays
// are read). Pointers into `layout`, which must outlive it.
struct HeaderRead {
  Dimensions d;
  std::vector<std::string> names;
  ShapeModel::Parts p;
  const InArray* basis = nullptr;
  const ordered_json* definitions = nullptr;
};

// `packedOnly`: a file whose basis is not packed is refused, before its packing is read.
Result<HeaderRead> readHeader(const FileLayout& layout, bool packedOnly) {
  const Header h(layout.header);
  HeaderRead r;
  BODYFIT_RETURN_IF_ERROR(readHeaderFields(h, r.d, r.names, r.p));
  BODYFIT_ASSIGN_OR_RETURN(r.basis, checkArrays(layout.arrays, r.d));
  const bool packed = storageOf(*r.basis).value() == BasisStorage::kPacked;
  if (packedOnly && !packed) return formatError("only packed files load in part");
  if (packed) BODYFIT_RETURN_IF_ERROR(readPacking(h, r.p));
  BODYFIT_ASSIGN_OR_RETURN(r.definitions, definitionsFor(h, r.d.v));
  return r;
}

}  // namespace

Result<ShapeModel> ShapeModel::fromBytes(const uint8_t* data, std::size_t size) {
  BODYFIT_ASSIGN_OR_RETURN(FileLayout layout, readLayout(data, size));
  BODYFIT_ASSIGN_OR_RETURN(HeaderRead header, readHeader(layout, false));
  auto& [d, names, p, basis, definitions] = header;
  ShapeModel model;
  BODYFIT_RETURN_IF_ERROR(readArrays(layout, *basis, d, p, model.basisScale_));
  BODYFIT_RETURN_IF_ERROR(readDefinitions(*definitions, names, p));
  model.parts_ = std::move(p);
  if (model.parts_.basisStorage == BasisStorage::kInt16)
    model.dequantiseBasis(layout.data + basis->offset);
  if (std::string why = inconsistency(model.parts_); !why.empty()) return formatError(why);
  return model;
}

}  // namespace bodyfit

namespace bodyfit {
namespace {

// A prefix of a file: its layout (dataBytes: the data present so far) and the whole file's size.
struct PrefixLayout {
  FileLayout layout;
  std::size_t fileBytes = 0;
};

// The envelope, the header (its checksum checked) and the array table of a file's first `size`
// bytes. ModelFormat "incomplete" until the header has arrived.
Result<PrefixLayout> readPrefixLayout(const uint8_t* data, std::size_t size) {
  const Status incomplete =
      formatError("incomplete: " + std::to_string(size) + " bytes do not hold the header yet");
  if (data == nullptr || size < io::kEnvelopeBytes + 4) return incomplete;
  uint32_t version = 0, headerBytes = 0;
  std::memcpy(&version, data + 8, 4);
  if (version == kLegacyVersion)
    return formatError("only files of version " + std::to_string(kShapeModelVersion) +
                       " load in part");
  BODYFIT_RETURN_IF_ERROR(io::openContainer(data, size, kFormat).status());
  std::memcpy(&headerBytes, data + 12, 4);
  const std::size_t headerEnd = align4(16 + static_cast<std::size_t>(headerBytes));
  if (headerEnd + 4 > size) return incomplete;
  uint32_t headerChecksum = 0;
  std::memcpy(&headerChecksum, data + headerEnd, 4);
  if (!checksumOk(data, headerEnd, headerChecksum))
    return formatError("header checksum mismatch (corrupt bytes)");
  PrefixLayout out;
  out.layout.data = data + headerEnd + 4;
  out.layout.dataBytes = size - headerEnd - 4;
  bool truncated = false;
  const std::string text(reinterpret_cast<const char*>(data + 16), headerBytes);
  BODYFIT_RETURN_IF_ERROR(parseHeader(text, std::size_t{1} << 31, out.layout, truncated));
  std::size_t dataEnd = 0;
  for (const InArray& a : out.layout.arrays)
    dataEnd = align4(static_cast<std::size_t>(a.offset + a.bytes));
  out.fileBytes = headerEnd + 4 + dataEnd + 4;
  return out;
}

// The joint Gaussian and regression of the leading k' weights and the M measurements: the
// marginal of (W, P), so conditioning on measurements gives the full model's leading weights.
void keepLeadingComponents(ShapeModel::Parts& p, Eigen::Index kept) {
  const Eigen::Index k = p.variances.size(), m = p.jointMean.size() - k;
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = 0; i < kept; ++i) rows.push_back(i);
  for (Eigen::Index i = 0; i < m; ++i) rows.push_back(k + i);
  Eigen::VectorXd jointMean(kept + m);
  Eigen::MatrixXd jointCovariance(kept + m, kept + m);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    jointMean[static_cast<Eigen::Index>(i)] = p.jointMean[rows[i]];
    for (std::size_t j = 0; j < rows.size(); ++j)
      jointCovariance(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          p.jointCovariance(rows[i], rows[j]);
  }
  p.jointMean = jointMean;
  p.jointCovariance = jointCovariance;
  p.variances = p.variances.head(kept).eval();
  p.explainedVariance = p.explainedVariance.head(kept).eval();
  p.regression = p.regression.topRows(kept).eval();
}

}  // namespace

Result<ShapeModel::Prefix> ShapeModel::fromPrefix(const uint8_t* data, std::size_t size) {
  BODYFIT_ASSIGN_OR_RETURN(PrefixLayout prefix, readPrefixLayout(data, size));
  if (size >= prefix.fileBytes) {
    BODYFIT_ASSIGN_OR_RETURN(ShapeModel full, fromBytes(data, prefix.fileBytes));
    return Prefix{std::move(full), prefix.fileBytes};
  }
  const FileLayout& layout = prefix.layout;
  BODYFIT_ASSIGN_OR_RETURN(HeaderRead header, readHeader(layout, true));
  auto& [d, names, p, basis, definitions] = header;
  for (const InArray& a : layout.arrays)
    if (&a != basis && a.offset + a.bytes > layout.dataBytes)
      return formatError("incomplete: " + std::to_string(size) + " of " +
                         std::to_string(prefix.fileBytes) + " bytes, array '" + a.name +
                         "' not yet in");
  // The basis's complete chunks (each checked by its own checksum as it is decoded).
  InArray part = *basis;
  part.unchecked = true;
  part.chunks.clear();
  part.bytes = 0;
  uint64_t components = 0;
  for (const Chunk& c : basis->chunks) {
    if (basis->offset + part.bytes + c.bytes > layout.dataBytes) break;
    part.chunks.push_back(c);
    part.bytes += c.bytes;
    components += c.components;
  }
  if (components == 0)
    return formatError("incomplete: " + std::to_string(size) + " of " +
                       std::to_string(prefix.fileBytes) + " bytes, not yet a component");
  part.shape[0] = components;
  FileLayout partial = layout;
  for (InArray& a : partial.arrays)
    if (a.name == "basis") a = part;
  ShapeModel model;
  BODYFIT_RETURN_IF_ERROR(readArrays(partial, part, d, p, model.basisScale_));
  BODYFIT_RETURN_IF_ERROR(readDefinitions(*definitions, names, p));
  keepLeadingComponents(p, static_cast<Eigen::Index>(components));
  model.basisScale_.resize(static_cast<std::size_t>(components));
  model.parts_ = std::move(p);
  if (std::string why = inconsistency(model.parts_); !why.empty()) return formatError(why);
  return Prefix{std::move(model), prefix.fileBytes};
}

}  // namespace bodyfit
