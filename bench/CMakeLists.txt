# Native benchmarks (Google Benchmark). Run: build/bin/bodyfit_bench (or ./dev bench).
find_package(benchmark REQUIRED)
add_executable(bodyfit_bench measure_bench.cpp refine_bench.cpp estimate_bench.cpp sizing_bench.cpp)
set_target_properties(bodyfit_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_include_directories(bodyfit_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/core/src)
target_link_libraries(bodyfit_bench PRIVATE bodyfit_basis_fixture bodyfit_tools benchmark::benchmark
                      GTest::gtest)
target_compile_definitions(bodyfit_bench PRIVATE
  BODYFIT_BASIS_PATH="${BODYFIT_BASIS}"
  BODYFIT_DATA_DIR="${CMAKE_SOURCE_DIR}/data")
add_dependencies(bodyfit_bench body_basis)
