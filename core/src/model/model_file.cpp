// The shape model's file format (layout in bodyfit/model.h): written deterministically, read
// defensively. The bytes may come from anywhere (a download, a user's file, a fuzzer), so every
// header field's type is checked, every size is checked against the bytes actually present before
// anything is allocated or read, and nothing throws.
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "bodyfit/mesh_codec.h"
#include "bodyfit/model.h"
#include "io/byte_io.h"

namespace bodyfit {
namespace {

using ordered_json = nlohmann::ordered_json;

constexpr char kMagic[8] = {'B', 'F', 'M', 'O', 'D', 'E', 'L', 0};
constexpr io::ContainerFormat kFormat = {"shape model", "a bodyfit shape model file", kMagic,
                                         kShapeModelVersion};
constexpr const char* kFormatName = "bodyfit shape model";
// Deep enough for any header this code writes (definitions nest 5 levels), shallow enough that
// serialising a hostile header again (recursive in nlohmann::json) cannot exhaust the stack.
constexpr int kMaxHeaderDepth = 32;
// Bounds that keep every size computation far from overflow (a body has ~13k vertices).
constexpr uint64_t kMaxCount = uint64_t{1} << 31;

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

enum class Dtype { kF32, kF64, kU32, kI16, kU8 };
struct DtypeInfo {
  Dtype dtype;
  const char* name;
  std::size_t size;
};
constexpr DtypeInfo kDtypes[] = {{Dtype::kF32, "f32", 4},
                                 {Dtype::kF64, "f64", 8},
                                 {Dtype::kU32, "u32", 4},
                                 {Dtype::kI16, "i16", 2},
                                 {Dtype::kU8, "u8", 1}};

const DtypeInfo& info(Dtype d) {
  for (const DtypeInfo& i : kDtypes)
    if (i.dtype == d) return i;
  return kDtypes[0];
}

// One array as written: its bytes and its table entry.
struct OutArray {
  std::string name;
  Dtype dtype;
  std::vector<uint64_t> shape;
  std::vector<uint8_t> bytes;
};

template <typename T>
OutArray makeArray(const std::string& name, Dtype dtype, std::vector<uint64_t> shape,
                   const std::vector<T>& values) {
  OutArray a{name, dtype, std::move(shape), {}};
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

// `truncated` tells a file too short for its table (reported before the checksum, as such) from
// other table errors (reported after it: they are usually corruption).
Status parseArrayTable(const ordered_json& table, std::size_t dataLimit, std::vector<InArray>& out,
                       bool& truncated) {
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
    // Element count, bounded by what the data section can hold: no overflow, no huge allocation.
    const uint64_t limit = dataLimit / info(a.dtype).size;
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
    if (a.bytes != a.count * info(a.dtype).size)
      return formatError("array '" + a.name + "': " + std::to_string(a.bytes) +
                         " bytes disagree with its shape " + shapeText(a.shape) + " of " + dtype);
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

// An array's values from the data section (`section` reads it from its first byte).
template <typename T>
Status readAs(io::ByteReader section, const InArray& a, std::vector<T>& out) {
  if (!section.seek(static_cast<std::size_t>(a.offset)) ||
      !section.getArray(static_cast<std::size_t>(a.count), out))
    return formatError("truncated: array '" + a.name + "'");
  return Status::ok();
}

template <typename T>
[[gnu::noinline]] Status checkFinite(const std::vector<T>& v, const std::string& name) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      return formatError("array '" + name + "' holds a non-finite value (NaN or inf) at element " +
                         std::to_string(i));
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
[[gnu::noinline]] Status readF64Matrix(const io::ByteReader& section, const InArray& a,
                                       uint64_t rows, uint64_t cols, Eigen::MatrixXd& out) {
  std::vector<double> values;
  BODYFIT_RETURN_IF_ERROR(readAs(section, a, values));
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
  ordered_json header;
  std::vector<InArray> arrays;
  const uint8_t* data = nullptr;  // the data section
  std::size_t dataBytes = 0;
};

// The header text: what the table is parsed from. `truncated` as parseArrayTable sets it.
Status parseHeader(const std::string& text, std::size_t dataLimit, FileLayout& out,
                   bool& truncated) {
  if (jsonDepth(text) > kMaxHeaderDepth) return formatError("header JSON nests too deep");
  out.header = ordered_json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (out.header.is_discarded() || !out.header.is_object())
    return formatError("header is not a JSON object");
  const ordered_json* table = nullptr;
  BODYFIT_RETURN_IF_ERROR(Header(out.header).array("arrays", table));
  return parseArrayTable(*table, dataLimit, out.arrays, truncated);
}

// The envelope, the header and its array table. They are parsed before the checksum is checked,
// so that a short file is reported as truncated; any other header error waits for the checksum,
// because a flipped byte is best reported as corruption.
Result<FileLayout> readLayout(const uint8_t* data, std::size_t size) {
  BODYFIT_ASSIGN_OR_RETURN(io::ByteReader r, io::openContainer(data, size, kFormat));
  uint32_t headerBytes = 0;
  std::string text;
  if (!r.get(headerBytes))
    return formatError("truncated (" + std::to_string(size) + " bytes, not even a file header)");
  if (!r.getString(headerBytes, text))
    return formatError("truncated: the header needs " + std::to_string(headerBytes) +
                       " bytes, the file has " + std::to_string(r.remaining()));
  if (!r.alignTo4()) return formatError("truncated after the header");
  FileLayout layout;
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

// Every array present, of the dtype and shape V, T, K, M imply, and no other; the basis may be
// f32 or i16 (then with its scales).
Result<const InArray*> checkArrays(const std::vector<InArray>& arrays, const Dimensions& d) {
  const InArray* basis = findArray(arrays, "basis");
  if (!basis) return formatError("array 'basis' is missing");
  if (basis->dtype != Dtype::kF32 && basis->dtype != Dtype::kI16)
    return formatError("array 'basis' has dtype " + std::string(info(basis->dtype).name) +
                       ", expected f32 or i16");
  const uint64_t v = d.v, t = d.t, k = d.k, m = d.m;
  std::vector<Expected> expected = {
      {"faces", Dtype::kU32, {t, 3}},          {"mean", Dtype::kF32, {v, 3}},
      {"basis", basis->dtype, {k, 3 * v}},     {"variances", Dtype::kF64, {k}},
      {"joint_mean", Dtype::kF64, {k + m}},    {"joint_covariance", Dtype::kF64, {k + m, k + m}},
      {"regression", Dtype::kF64, {k, m + 1}},
  };
  if (basis->dtype == Dtype::kI16)
    expected.insert(expected.begin() + 3, {"basis_scale", Dtype::kF32, {k}});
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

// faces and mean, checked; the f32 basis (an i16 basis is dequantised by the caller, with the
// scales read here into `basisScale`); the f64 arrays.
Status readArrays(const FileLayout& layout, const InArray& basis, const Dimensions& d,
                  ShapeModel::Parts& p, std::vector<float>& basisScale) {
  const io::ByteReader section(layout.data, layout.dataBytes);
  auto array = [&](const char* name) -> const InArray& { return *findArray(layout.arrays, name); };
  BODYFIT_RETURN_IF_ERROR(readAs(section, array("faces"), p.faces));
  BODYFIT_RETURN_IF_ERROR(checkFaces(p.faces, d.v));
  std::vector<float> mean;
  BODYFIT_RETURN_IF_ERROR(readAs(section, array("mean"), mean));
  BODYFIT_RETURN_IF_ERROR(checkFinite(mean, "mean"));
  p.mean = toDouble(mean);
  if (basis.dtype == Dtype::kI16) {
    BODYFIT_RETURN_IF_ERROR(readAs(section, array("basis_scale"), basisScale));
    BODYFIT_RETURN_IF_ERROR(checkFinite(basisScale, "basis_scale"));
    for (float s : basisScale)
      if (!(s > 0)) return formatError("array 'basis_scale' must be positive");
    p.basisStorage = BasisStorage::kInt16;
  } else {
    std::vector<float> values;
    BODYFIT_RETURN_IF_ERROR(readAs(section, basis, values));
    BODYFIT_RETURN_IF_ERROR(checkFinite(values, "basis"));
    p.basis = Eigen::Map<const Eigen::MatrixXf>(values.data(), static_cast<Eigen::Index>(3 * d.v),
                                                static_cast<Eigen::Index>(d.k))
                  .cast<double>();
    p.basisStorage = BasisStorage::kFloat32;
  }
  const uint64_t k = d.k, m = d.m;
  Eigen::MatrixXd variances, jointMean;
  BODYFIT_RETURN_IF_ERROR(readF64Matrix(section, array("variances"), k, 1, variances));
  BODYFIT_RETURN_IF_ERROR(readF64Matrix(section, array("joint_mean"), k + m, 1, jointMean));
  BODYFIT_RETURN_IF_ERROR(
      readF64Matrix(section, array("joint_covariance"), k + m, k + m, p.jointCovariance));
  BODYFIT_RETURN_IF_ERROR(readF64Matrix(section, array("regression"), k, m + 1, p.regression));
  p.variances = variances.col(0);
  p.jointMean = jointMean.col(0);
  if (p.rig) {  // its consistency is checked with the whole model's (rigInconsistency)
    BODYFIT_RETURN_IF_ERROR(readAs(section, array("rig_tap_vertices"), p.rig->tapVertices));
    BODYFIT_RETURN_IF_ERROR(readAs(section, array("rig_tap_weights"), p.rig->tapWeights));
    BODYFIT_RETURN_IF_ERROR(readAs(section, array("rig_skin_joints"), p.rig->skinJoints));
    BODYFIT_RETURN_IF_ERROR(readAs(section, array("rig_skin_weights"), p.rig->skinWeights));
  }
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

std::vector<uint8_t> ShapeModel::toBytes() const {
  const Parts& p = parts_;
  const uint64_t v = p.vertexCount, t = p.faces.size() / 3, k = components(),
                 m = measurementCount();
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
  if (p.rig)
    h["rig"] = {{"version", kRigVersion},
                {"bones", p.rig->boneNames},
                {"parents", p.rig->parents},
                {"taps", p.rig->taps}};

  std::vector<OutArray> arrays;
  arrays.push_back(makeArray("faces", Dtype::kU32, {t, 3}, p.faces));
  std::vector<float> mean(p.mean.data(), p.mean.data() + p.mean.size());
  arrays.push_back(makeArray("mean", Dtype::kF32, {v, 3}, mean));
  if (p.basisStorage == BasisStorage::kInt16) {
    arrays.push_back(makeArray("basis", Dtype::kI16, {k, 3 * v}, quantisedBasis()));
    arrays.push_back(makeArray("basis_scale", Dtype::kF32, {k}, basisScale_));
  } else {
    const Eigen::MatrixXf basis = p.basis.cast<float>();  // column-major: direction k contiguous
    arrays.push_back(makeArray("basis", Dtype::kF32, {k, 3 * v},
                               std::vector<float>(basis.data(), basis.data() + basis.size())));
  }
  arrays.push_back(makeArray("variances", Dtype::kF64, {k},
                             std::vector<double>(p.variances.data(), p.variances.data() + k)));
  arrays.push_back(makeArray("joint_mean", Dtype::kF64, {k + m},
                             std::vector<double>(p.jointMean.data(), p.jointMean.data() + k + m)));
  arrays.push_back(
      makeArray("joint_covariance", Dtype::kF64, {k + m, k + m}, rowMajor(p.jointCovariance)));
  arrays.push_back(makeArray("regression", Dtype::kF64, {k, m + 1}, rowMajor(p.regression)));
  if (const Rig* rig = p.rig ? &*p.rig : nullptr) {
    const uint64_t j = rig->boneCount(), taps = rig->taps;
    arrays.push_back(makeArray("rig_tap_vertices", Dtype::kU32, {j, taps}, rig->tapVertices));
    arrays.push_back(makeArray("rig_tap_weights", Dtype::kF32, {j, taps}, rig->tapWeights));
    arrays.push_back(
        makeArray("rig_skin_joints", Dtype::kU8, {v, kSkinInfluences}, rig->skinJoints));
    arrays.push_back(
        makeArray("rig_skin_weights", Dtype::kU8, {v, kSkinInfluences}, rig->skinWeights));
  }

  ordered_json table = ordered_json::array();
  std::size_t offset = 0;
  for (const OutArray& a : arrays) {
    table.push_back({{"name", a.name},
                     {"dtype", info(a.dtype).name},
                     {"shape", a.shape},
                     {"offset", offset},
                     {"bytes", a.bytes.size()}});
    offset = align4(offset + a.bytes.size());
  }
  h["arrays"] = table;
  const std::string text = dumpSafe(h);

  io::ByteWriter w;
  w.putMagicAndVersion(kFormat);
  w.put(static_cast<uint32_t>(text.size()));
  w.putBytes(text.data(), text.size());
  w.alignTo4();
  for (const OutArray& a : arrays) {
    w.putArray(a.bytes);
    w.alignTo4();
  }
  return w.finishWithChecksum();
}

Result<ShapeModel> ShapeModel::fromBytes(const uint8_t* data, std::size_t size) {
  BODYFIT_ASSIGN_OR_RETURN(FileLayout layout, readLayout(data, size));
  const Header h(layout.header);
  Dimensions d;
  std::vector<std::string> names;
  Parts p;
  BODYFIT_RETURN_IF_ERROR(readHeaderFields(h, d, names, p));
  BODYFIT_ASSIGN_OR_RETURN(const InArray* basis, checkArrays(layout.arrays, d));
  BODYFIT_ASSIGN_OR_RETURN(const ordered_json* definitions, definitionsFor(h, d.v));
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
