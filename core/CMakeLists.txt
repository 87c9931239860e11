# The core: std, Eigen and header-only numerics; no file system, no iostream (docs/design.md §2).
add_library(bodyfit_core STATIC
  src/status.cpp
  src/geometry/mesh.cpp
  src/geometry/halfedge.cpp
  src/geometry/mesh_codec.cpp
  src/geometry/plane_cut.cpp
  src/geometry/convex_hull.cpp
  src/geometry/shortest_path.cpp
  src/geometry/surface_path.cpp
  src/geometry/self_intersection.cpp
  src/measure/measurement_set.cpp
  src/measure/girth.cpp
  src/measure/measure.cpp
  src/measure/contact_exempt.cpp
  src/model/shape_model.cpp
  src/model/model_file.cpp
  src/model/basis_predictor.cpp
  src/model/conditional.cpp
  src/model/explain.cpp
  src/fit/refine.cpp
  src/fit/untangle.cpp
  src/fit/estimate.cpp
  src/fit/stage1.cpp
  src/rig/rig.cpp
)
target_include_directories(bodyfit_core PUBLIC include PRIVATE src)
target_link_libraries(bodyfit_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)
# The packed model file's vertex codec (bodyfit/vertex_codec.h): Debian's libmeshoptimizer
# natively; the wasm build links its own (wasm/vertex_codec_js.cpp, the npm package's decoder).
if(NOT EMSCRIPTEN)
  find_package(meshoptimizer 0.18 REQUIRED)
  target_sources(bodyfit_core PRIVATE src/model/vertex_codec_meshopt.cpp)
  target_link_libraries(bodyfit_core PUBLIC meshoptimizer::meshoptimizer)
endif()
target_compile_options(bodyfit_core PRIVATE -Wall -Wextra -Wpedantic)
bodyfit_sanitize(bodyfit_core)

# Size recommendation: the sizing model, size charts and the recommendation. It needs neither the
# mesh model nor the measurer, so a sizing-only build links just this and the status type.
add_library(bodyfit_sizing STATIC
  src/sizing/sizing_model.cpp
  src/sizing/size_chart.cpp
  src/sizing/recommend.cpp
  src/sizing/from_shape_model.cpp
  src/sizing/sizing_json.cpp
)
target_include_directories(bodyfit_sizing PUBLIC include PRIVATE src)
target_link_libraries(bodyfit_sizing PUBLIC bodyfit_core)
target_compile_options(bodyfit_sizing PRIVATE -Wall -Wextra -Wpedantic)
bodyfit_sanitize(bodyfit_sizing)

# Build-only code (never in the browser module): the MakeHuman slider basis, its derivatives and
# the trainer, which the tools and the tests use to build the models. Its headers are not public
# headers of the runtime: they live in offline/include, which the wasm build never sees.
if(NOT EMSCRIPTEN)
  add_library(bodyfit_offline STATIC
    offline/src/body_basis.cpp
    offline/src/macro_weights.cpp
    offline/src/body_jacobian.cpp
    offline/src/train.cpp
  )
  target_include_directories(bodyfit_offline PUBLIC offline/include PRIVATE src)
  target_link_libraries(bodyfit_offline PUBLIC bodyfit_core)
  target_compile_options(bodyfit_offline PRIVATE -Wall -Wextra -Wpedantic)
  bodyfit_sanitize(bodyfit_offline)
endif()
