# The browser module: the core plus a thin embind layer, as one ES module + .wasm for browsers and
# workers (TOOLCHAIN.md: -sEXPORT_ES6 with a node environment is broken, so node tests pass
# wasmBinary and run this very file).
add_executable(bodyfit_wasm bindings.cpp)
target_link_libraries(bodyfit_wasm PRIVATE bodyfit_core)
set_target_properties(bodyfit_wasm PROPERTIES
  OUTPUT_NAME bodyfit_core
  SUFFIX ".mjs"
  RUNTIME_OUTPUT_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/dist")
target_compile_options(bodyfit_wasm PRIVATE -O3)
target_compile_options(bodyfit_core PRIVATE -O3)
target_link_options(bodyfit_wasm PRIVATE
  -O3
  --bind
  -sMODULARIZE=1
  -sEXPORT_ES6=1
  -sEXPORT_NAME=createBodyfitModule
  -sENVIRONMENT=web,worker
  -sALLOW_MEMORY_GROWTH=1
  -sFILESYSTEM=0
  -sASSERTIONS=0)
