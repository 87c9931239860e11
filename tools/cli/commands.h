// The bodyfit CLI's subcommands. Each returns a process exit code and prints its own errors.
#pragma once

#include <string>

#include "bodyfit/body_basis.h"
#include "bodyfit/estimate.h"
#include "bodyfit/measure.h"
#include "bodyfit/model.h"
#include "cli/args.h"

namespace bodyfit::cli {

// Where `import-makehuman` writes the basis by default and the other commands look for it:
// <folder of the executable>/../data/body_basis.bin, i.e. build/data/body_basis.bin.
std::string defaultBasisPath();
Result<BodyBasis> loadBasis(const Args& args);
// A model file; errors name the path.
Result<ShapeModel> readModel(const std::string& path);
// The model --model names; InvalidArgument when it is not given.
Result<ShapeModel> loadModel(const Args& args);
// Writes a mesh as .obj, or as .bfm (bodyfit's binary mesh) when the path ends in ".bfm".
Status writeMesh(const std::string& path, const Mesh& mesh, const std::string& comment);
// Prints "bodyfit <command>: <CodeName>: <message>" to stderr and returns exit code 1.
int fail(const std::string& command, const Status& status);

int runImportMakehuman(const Args& args);
int runTemplate(const Args& args);
int runBody(const Args& args);
int runSliders(const Args& args);
int runAnsurStats(const Args& args);
int runFindLandmarks(const Args& args);
int runMeasure(const Args& args);
int runEstimate(const Args& args);
int runEval(const Args& args);
int runBuildModels(const Args& args);
int runTrain(const Args& args);
int runModelInfo(const Args& args);
int runPackModel(const Args& args);
int runPopulation(const Args& args);
int runRigModel(const Args& args);

// A JSON object {name: value} of measurements (mm; body_mass in kg).
Result<MeasurementValues> readMeasurements(const std::string& path);

int runSize(const Args& args);
int runSizing(const Args& args);
int runSizeCharts(const Args& args);
int runEvalSizing(const Args& args);

// data/measurements.json as the build copies it: <folder of the executable>/../data/.
std::string defaultDefinitionsPath();
Result<MeasurementSet> loadDefinitions(const Args& args);

}  // namespace bodyfit::cli
