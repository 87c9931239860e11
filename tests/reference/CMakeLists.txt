# Independent references: for the girth geometry, CGAL's Polygon_mesh_slicer and convex_hull_2
# against cutLoops and convexHull, and against the girths Measurer reports for
# data/measurements.json, on many bodies (toolchain.md §6); for the surface paths of the geodesic
# measurements, CGAL's exact Surface_mesh_shortest_path. Test-only: CGAL (header-only, with GMP
# and MPFR) is never linked into the core, the tools or the wasm build. One translation unit per
# reference, since each takes ~20 s to compile.
add_executable(bodyfit_cgal_tests
  cgal_girth_test.cpp
  cgal_geodesic_test.cpp
)
target_link_libraries(bodyfit_cgal_tests PRIVATE bodyfit_basis_fixture bodyfit_tools CGAL::CGAL gmp
                      mpfr GTest::gtest_main)
target_include_directories(bodyfit_cgal_tests PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/.. ${CMAKE_SOURCE_DIR}/core/src)
target_compile_definitions(bodyfit_cgal_tests PRIVATE
  BODYFIT_BASIS_PATH="${BODYFIT_BASIS}"
  BODYFIT_DATA_DIR="${CMAKE_SOURCE_DIR}/data")
add_dependencies(bodyfit_cgal_tests body_basis)
gtest_discover_tests(bodyfit_cgal_tests DISCOVERY_TIMEOUT 60)
