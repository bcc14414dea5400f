# Google Benchmark programs (docs/BENCHMARKS.md).
find_package(benchmark REQUIRED)
add_executable(simulator_benchmark simulator_benchmark.cc)
target_link_libraries(simulator_benchmark PRIVATE astroconv::sim benchmark::benchmark astroconv_warnings)
add_executable(evaluator_benchmark evaluator_benchmark.cc)
target_link_libraries(evaluator_benchmark PRIVATE astroconv::core benchmark::benchmark svm astroconv_warnings)
