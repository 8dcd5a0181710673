# Benchmarks (Google Benchmark): `cmake --build build --target bench` builds and runs them.
find_package(benchmark REQUIRED)
add_executable(pitlane_bench trim_bench.cpp)
target_link_libraries(pitlane_bench PRIVATE pitlane_api pitlane_solver benchmark::benchmark)
target_compile_definitions(pitlane_bench PRIVATE PITLANE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_custom_target(bench COMMAND pitlane_bench --benchmark_min_time=0.5 DEPENDS pitlane_bench USES_TERMINAL)
