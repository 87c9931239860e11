include(GoogleTest)

# The body-basis fixture, compiled once for every executable that loads the basis (these tests,
# the CGAL reference tests, the benchmarks).
add_library(bodyfit_basis_fixture OBJECT core/basis_fixture.cpp)
target_link_libraries(bodyfit_basis_fixture PUBLIC bodyfit_tools GTest::gtest)
target_include_directories(bodyfit_basis_fixture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(bodyfit_basis_fixture PRIVATE BODYFIT_BASIS_PATH="${BODYFIT_BASIS}")
bodyfit_sanitize(bodyfit_basis_fixture)

add_executable(bodyfit_tests
  core/test_meshes.cpp
  core/cli_run.cpp
  core/status_test.cpp
  core/mesh_test.cpp
  core/halfedge_test.cpp
  core/obj_io_test.cpp
  core/mesh_codec_test.cpp
  core/body_basis_test.cpp
  core/makehuman_import_test.cpp
  core/cli_test.cpp
  core/plane_cut_test.cpp
  core/convex_hull_test.cpp
  core/ansur_stats_test.cpp
  core/measure_test.cpp
  core/surface_path_test.cpp
  core/body_jacobian_test.cpp
  core/population_test.cpp
  core/default_models_test.cpp
  core/model_test.cpp
  core/packed_model_test.cpp
  core/basis_predictor_test.cpp
  core/model_fuzz_corpus_test.cpp
  core/refine_test.cpp
  core/estimate_test.cpp
  core/untangle_test.cpp
  core/eval_test.cpp
  core/sizing_test.cpp
  core/sizing_cli_test.cpp
)
target_link_libraries(bodyfit_tests PRIVATE bodyfit_basis_fixture bodyfit_tools bodyfit_sizing
                      GTest::gtest_main)
bodyfit_sanitize(bodyfit_tests)
# Tests may reach private core headers (geometry/plane_cut.h ...) to test them directly.
target_include_directories(bodyfit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/core/src)
target_compile_definitions(bodyfit_tests PRIVATE
  BODYFIT_BASIS_PATH="${BODYFIT_BASIS}"
  BODYFIT_DATA_DIR="${CMAKE_SOURCE_DIR}/data"
  BODYFIT_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
  BODYFIT_MAKEHUMAN_DIR="${BODYFIT_MAKEHUMAN_DIR}"
  BODYFIT_CLI_PATH="$<TARGET_FILE:bodyfit>")
add_dependencies(bodyfit_tests body_basis)
gtest_discover_tests(bodyfit_tests DISCOVERY_TIMEOUT 60)

# The rig (issue 17) in its own executable: it needs the committed models and the basis only.
add_executable(bodyfit_rig_tests core/rig_test.cpp)
target_link_libraries(bodyfit_rig_tests PRIVATE bodyfit_basis_fixture bodyfit_tools GTest::gtest_main)
bodyfit_sanitize(bodyfit_rig_tests)
target_include_directories(bodyfit_rig_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(bodyfit_rig_tests PRIVATE BODYFIT_DATA_DIR="${CMAKE_SOURCE_DIR}/data")
add_dependencies(bodyfit_rig_tests body_basis)
gtest_discover_tests(bodyfit_rig_tests DISCOVERY_TIMEOUT 60)

# The CGAL reference for the girth geometry, only where CGAL is installed (libcgal-dev). Not in
# the sanitizer build: it checks our numbers against CGAL's, not memory safety, and CGAL under
# ASan doubles that build's time.
find_package(CGAL QUIET)
if(CGAL_FOUND AND NOT BODYFIT_SANITIZE)
  add_subdirectory(reference)
endif()
