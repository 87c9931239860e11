# The browser module: the core plus a thin embind layer, as one ES module + .wasm for browsers and
# workers (docs/toolchain.md §2: -sEXPORT_ES6 with a node environment is broken, so node tests pass
# wasmBinary and run this very file).
#
# No C++ exceptions: the core reports every failure as a Status (nlohmann::json is used through
# its non-throwing calls), and nothing in it throws or catches. -fno-exceptions makes that a
# compile error, not a convention; what a library would still throw (std::bad_alloc when memory
# runs out) aborts the module, as an uncaught exception did before. Until stage 1's comparison
# solver (LBFGSpp, which throws on line-search trouble) left the core, the module was built with
# wasm exception handling (-fwasm-exceptions). Removing those solvers and exceptions together took
# the module from 699,575 to 584,918 bytes (gzip -9: 249,043 to 214,664); the .mjs is unchanged.
#
# SIMD: -msimd128 lets LLVM auto-vectorise plain loops (Eigen 3.4 has no wasm SIMD kernels):
# full estimates ~15-20 % faster (21-24 / 34-37 / 46-48 ms without), for +34 KB raw / +11 KB gzip.
option(BODYFIT_WASM_SIMD "Build the wasm module with -msimd128" ON)
# Where bodyfit_core.mjs/.wasm go: the package's dist/ (other folders for comparison builds).
set(BODYFIT_WASM_OUT_DIR "${CMAKE_CURRENT_SOURCE_DIR}/dist" CACHE PATH "Output folder")

# -Os was measured for its smaller code (485 KB raw / 195 KB gzip against 674 / 241 KB, so less
# for V8 to compile on a first load): estimates ran 9-15x slower (linear 9 ms, full 220-380 ms
# against 1 and 12-26 ms in node), Eigen's kernels without their inlining. So -O3.
set(BODYFIT_WASM_OPT "-O3" CACHE STRING "Optimisation level of the wasm module (-O3, -O2, -Os)")
set(wasm_flags ${BODYFIT_WASM_OPT} -fno-exceptions)
if(BODYFIT_WASM_SIMD)
  list(APPEND wasm_flags -msimd128)
endif()

add_executable(bodyfit_wasm bindings.cpp sizing_bindings.cpp vertex_codec_js.cpp)
target_link_libraries(bodyfit_wasm PRIVATE bodyfit_core bodyfit_sizing)
# The module reports the package's version: written once, in package.json.
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/package.json" wasm_package_json)
string(JSON wasm_package_version GET "${wasm_package_json}" version)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS package.json)
target_compile_definitions(bodyfit_wasm PRIVATE BODYFIT_WASM_VERSION="${wasm_package_version}")
set_target_properties(bodyfit_wasm PROPERTIES
  OUTPUT_NAME bodyfit_core
  SUFFIX ".mjs"
  RUNTIME_OUTPUT_DIRECTORY "${BODYFIT_WASM_OUT_DIR}")
# Compile and link with the same flags.
target_compile_options(bodyfit_wasm PRIVATE ${wasm_flags})
target_compile_options(bodyfit_core PRIVATE ${wasm_flags})
target_compile_options(bodyfit_sizing PRIVATE ${wasm_flags})
# Binaryen's -O3 inlines every function that has one caller, whatever its size, and it does not
# see LLVM's [[gnu::noinline]]: the out-of-line loops of the model reader (model_file.cpp,
# measurement_set.cpp) were back inside fromBytes (35 KB) and fromJson (30 KB). V8 tiers a hot
# wasm function up whole, in the background, so loading a model cost 0.82-0.88 s of optimising
# compiles (node --trace-wasm-compilation-times), mostly of functions that run once, beside the
# page's first frame on 2 cores. Above 200 (Binaryen's size units; its default for other inlining
# is 20) a function keeps its own body: 0.52-0.56 s; estimates unchanged (bench/wasm_bench.mjs).
set(wasm_link_flags -sBINARYEN_EXTRA_PASSES=--one-caller-inline-max-function-size=200)
# How both modules are linked: one ES module factory each, for browsers and workers, growing memory,
# no file system, no assertions.
set(module_link_flags --bind -sMODULARIZE=1 -sEXPORT_ES6=1 -sENVIRONMENT=web,worker
    -sALLOW_MEMORY_GROWTH=1 -sFILESYSTEM=0 -sASSERTIONS=0)
target_link_options(bodyfit_wasm PRIVATE
  ${wasm_flags}
  ${wasm_link_flags}
  ${module_link_flags}
  -sEXPORT_NAME=createBodyfitModule
  -sMAXIMUM_MEMORY=2GB)

# The sizing-only module (bodyfit_sizing.mjs/.wasm): what the size advisor (src/advisor/) fetches
# for a first recommendation — the sizing bindings and bodyfit_sizing, none of the mesh model,
# measurer or estimator (a static link pulls in only what the bindings reach). -O2, not -Os: a
# recommendation with ask-next runs its draw loop over ~7000 draws through Eigen, whose expression
# templates only become tight loops when inlined (docs/toolchain.md: -Os made Eigen code far slower);
# at -Os a recommendation took ~7x as long as in the full module, for 8 KB gzip saved
# (docs/size-advisor.md has the figures).
# A plain variable, not a cache entry: a build dir configured when this was -Os picks it up.
set(sizing_wasm_opt -O2)
# No -msimd128: at -O2 the recommendation already takes as long as in the full (SIMD) module.
set(sizing_wasm_flags ${sizing_wasm_opt} -fno-exceptions)
# bodyfit_sizing's own sources again, compiled at that level (the library target is compiled -O3
# for the full module): LLVM's -O3 inlining copied the JSON parser into every caller.
get_target_property(sizing_sources bodyfit_sizing SOURCES)
list(FILTER sizing_sources EXCLUDE REGEX "from_shape_model")
list(TRANSFORM sizing_sources PREPEND "${PROJECT_SOURCE_DIR}/core/")
add_library(bodyfit_sizing_small STATIC ${sizing_sources})
target_include_directories(bodyfit_sizing_small PUBLIC ${PROJECT_SOURCE_DIR}/core/include
                           PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
target_link_libraries(bodyfit_sizing_small PUBLIC bodyfit_core Eigen3::Eigen
                      nlohmann_json::nlohmann_json)
target_compile_options(bodyfit_sizing_small PRIVATE ${sizing_wasm_flags})
add_executable(bodyfit_sizing_wasm sizing_bindings.cpp)
target_link_libraries(bodyfit_sizing_wasm PRIVATE bodyfit_sizing_small)
target_compile_definitions(bodyfit_sizing_wasm PRIVATE BODYFIT_SIZING_ONLY=1)
target_compile_options(bodyfit_sizing_wasm PRIVATE ${sizing_wasm_flags})
set_target_properties(bodyfit_sizing_wasm PROPERTIES
  OUTPUT_NAME bodyfit_sizing
  SUFFIX ".mjs"
  RUNTIME_OUTPUT_DIRECTORY "${BODYFIT_WASM_OUT_DIR}")
target_link_options(bodyfit_sizing_wasm PRIVATE
  ${sizing_wasm_flags}
  ${module_link_flags}
  -sEXPORT_NAME=createBodyfitSizingModule)
# The sizing files ship in the package beside the module (dist/sizing/), where the advisor finds
# them by URL; re-copied whenever data/sizing/ changes.
foreach(sex female male)
  configure_file("${PROJECT_SOURCE_DIR}/data/sizing/${sex}.json"
                 "${BODYFIT_WASM_OUT_DIR}/sizing/${sex}.json" COPYONLY)
endforeach()
