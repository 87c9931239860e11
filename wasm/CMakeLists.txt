# The browser module: the core plus a thin embind layer, as one ES module + .wasm for browsers and
# workers (TOOLCHAIN.md: -sEXPORT_ES6 with a node environment is broken, so node tests pass
# wasmBinary and run this very file).
#
# Exceptions: LBFGSpp (stage 1) reports line-search trouble by throwing and estimate.cpp catches
# it, so the module needs C++ exception catching; without it a throw would unwind straight into JS
# as a bare number. Measured on this machine (bench/wasm_bench.mjs, node 20, dev model; see
# wasm/README.md): native wasm exception handling (-fwasm-exceptions) against emscripten's
# JS-based catching (-fexceptions, every call that may throw goes through a JS invoke_* trampoline).
# BODYFIT_WASM_EH picks one: wasm (default, smaller and faster), js, or none (catching disabled).
# SIMD: -msimd128 lets LLVM auto-vectorise Eigen's loops (Chromium, Firefox, Safari 16.4+, node).
set(BODYFIT_WASM_EH "wasm" CACHE STRING "C++ exceptions in the wasm module: wasm | js | none")
option(BODYFIT_WASM_SIMD "Build the wasm module with -msimd128" ON)
# Where bodyfit_core.mjs/.wasm go: the package's dist/ (other folders for comparison builds).
set(BODYFIT_WASM_OUT_DIR "${CMAKE_CURRENT_SOURCE_DIR}/dist" CACHE PATH "Output folder")

set(wasm_flags -O3)
if(BODYFIT_WASM_EH STREQUAL "wasm")
  list(APPEND wasm_flags -fwasm-exceptions)
elseif(BODYFIT_WASM_EH STREQUAL "js")
  list(APPEND wasm_flags -fexceptions)
elseif(NOT BODYFIT_WASM_EH STREQUAL "none")
  message(FATAL_ERROR "BODYFIT_WASM_EH must be wasm, js or none, not '${BODYFIT_WASM_EH}'")
endif()
if(BODYFIT_WASM_SIMD)
  list(APPEND wasm_flags -msimd128)
endif()

add_executable(bodyfit_wasm bindings.cpp)
target_link_libraries(bodyfit_wasm PRIVATE bodyfit_core)
set_target_properties(bodyfit_wasm PROPERTIES
  OUTPUT_NAME bodyfit_core
  SUFFIX ".mjs"
  RUNTIME_OUTPUT_DIRECTORY "${BODYFIT_WASM_OUT_DIR}")
# Compile and link with the same flags: exception handling must be on in both.
target_compile_options(bodyfit_wasm PRIVATE ${wasm_flags})
target_compile_options(bodyfit_core PRIVATE ${wasm_flags})
target_link_options(bodyfit_wasm PRIVATE
  ${wasm_flags}
  --bind
  -sMODULARIZE=1
  -sEXPORT_ES6=1
  -sEXPORT_NAME=createBodyfitModule
  -sENVIRONMENT=web,worker
  -sALLOW_MEMORY_GROWTH=1
  -sMAXIMUM_MEMORY=2GB
  -sFILESYSTEM=0
  -sASSERTIONS=0)
