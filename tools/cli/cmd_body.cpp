// Subcommands that work from the body basis: import-makehuman, template, body, sliders.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bodyfit/mesh_codec.h"
#include "cli/commands.h"
#include "io/file_io.h"
#include "io/obj_io.h"
#include "makehuman/makehuman_import.h"

namespace bodyfit::cli {
namespace fs = std::filesystem;

std::string defaultBasisPath() {
  std::error_code ec;
  const fs::path exe = fs::canonical("/proc/self/exe", ec);
  if (ec) return "build/data/body_basis.bin";
  return (exe.parent_path().parent_path() / "data" / "body_basis.bin").string();
}

int fail(const std::string& command, const Status& status) {
  std::fprintf(stderr, "bodyfit %s: %s\n", command.c_str(), status.toString().c_str());
  return 1;
}

Result<BodyBasis> loadBasis(const Args& args) {
  const std::string path = args.get("basis", defaultBasisPath());
  auto bytes = io::readFile(path);
  if (!bytes.isOk())
    return Status(ErrorCode::kIo, bytes.status().message() +
                                      " (build it with `bodyfit import-makehuman`, which the "
                                      "CMake build runs, or pass --basis)");
  auto basis = BodyBasis::fromBytes(bytes.value().data(), bytes.value().size());
  if (!basis.isOk()) return Status(basis.status().code(), path + ": " + basis.status().message());
  return basis;
}

Status writeMesh(const std::string& path, const Mesh& mesh, const std::string& comment) {
  if (fs::path(path).extension() == ".bfm") return io::writeFile(path, encodeMesh(mesh));
  return io::writeObj(path, mesh, comment);
}

int runImportMakehuman(const Args& args) {
  const std::string pkg = args.get("package", makehuman::kDefaultPackageDir);
  auto basis = makehuman::importBodyBasis(pkg);
  if (!basis.isOk()) return fail(args.command, basis.status());
  const std::string out = args.get("out", defaultBasisPath());
  const std::vector<uint8_t> bytes = basis.value().toBytes();
  if (Status s = io::writeFile(out, bytes); !s.isOk()) return fail(args.command, s);
  std::printf("body basis: %s (%zu bytes, %zu targets, %zu sliders)\n", out.c_str(), bytes.size(),
              basis.value().targets().size(), basis.value().sliders().size());
  if (args.has("default-body")) {
    auto body = basis.value().build({});
    if (!body.isOk()) return fail(args.command, body.status());
    const std::string path = args.get("default-body");
    if (Status s = writeMesh(path, body.value(), "bodyfit default body (MakeHuman macros 0.5)");
        !s.isOk())
      return fail(args.command, s);
    std::printf("default body: %s\n", path.c_str());
  }
  return 0;
}

int runTemplate(const Args& args) {
  if (!args.has("out"))
    return fail(args.command, Status(ErrorCode::kInvalidArgument, "--out FILE is required"));
  auto basis = loadBasis(args);
  if (!basis.isOk()) return fail(args.command, basis.status());
  const Status s = writeMesh(args.get("out"), basis.value().alignedTemplate(),
                             "bodyfit template: MakeHuman base mesh, mm, feet on y = 0");
  return s.isOk() ? 0 : fail(args.command, s);
}

int runBody(const Args& args) {
  if (!args.has("out"))
    return fail(args.command, Status(ErrorCode::kInvalidArgument, "--out FILE is required"));
  auto values = parseSliderList(args.get("set"));
  if (!values.isOk()) return fail(args.command, values.status());
  auto basis = loadBasis(args);
  if (!basis.isOk()) return fail(args.command, basis.status());
  auto body = basis.value().build(values.value());
  if (!body.isOk()) return fail(args.command, body.status());
  const Status s = writeMesh(args.get("out"), body.value(), "bodyfit body: " + args.get("set"));
  return s.isOk() ? 0 : fail(args.command, s);
}

int runSliders(const Args& args) {
  auto basis = loadBasis(args);
  if (!basis.isOk()) return fail(args.command, basis.status());
  nlohmann::json list = nlohmann::json::array();
  for (const SliderInfo& s : basis.value().sliders())
    list.push_back({{"name", s.name},
                    {"group", s.group},
                    {"min", s.min},
                    {"max", s.max},
                    {"default", s.defaultValue}});
  std::printf("%s\n", list.dump(2).c_str());
  return 0;
}

}  // namespace bodyfit::cli
