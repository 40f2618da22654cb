# Benchmarks (make bench): not tests. Each writes a table; scripts/bench.sh collects them.
find_package(benchmark REQUIRED)
add_executable(bench_search bench_search.cpp)
target_link_libraries(bench_search PRIVATE granular_core benchmark::benchmark)
add_executable(bench_shuffle bench_shuffle.cpp)
target_link_libraries(bench_shuffle PRIVATE granular_core benchmark::benchmark)
