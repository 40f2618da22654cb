# Benchmarks (make bench): not tests. Each writes a table; scripts/bench.sh collects them.
# The google-benchmark programs need libbenchmark-dev, which scripts/install-deps.sh installs only
# for `make bench`: without it they are left out, so `make` / `make test` configure on a machine
# that has only the core packages.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_search bench_search.cpp)
  target_link_libraries(bench_search PRIVATE granular_core benchmark::benchmark)
  add_executable(bench_shuffle bench_shuffle.cpp)
  target_link_libraries(bench_shuffle PRIVATE granular_core benchmark::benchmark)
else()
  message(STATUS "libbenchmark-dev not found: bench_search and bench_shuffle are not built (make bench installs it)")
endif()
# Conditioning of K near jamming, solver iterations against Z' - 2D (plain program, CSV;
# docs/robustness.md, "Conditioning").
if(NOT "mechanics" IN_LIST GRANULAR_SKIP)
  add_executable(bench_conditioning conditioning/main.cpp)
  target_link_libraries(bench_conditioning PRIVATE granular_mechanics granular_core)
endif()
# Thread speed-up of the engine's stages on a tiled jammed packing (plain program, CSV;
# docs/performance.md, "Threads").
if(NOT "mechanics" IN_LIST GRANULAR_SKIP)
  add_executable(bench_threads threads/main.cpp)
  target_link_libraries(bench_threads PRIVATE granular_mechanics granular_core)
endif()
# Solvers on compacted packings: relaxation, CG, LDLT, CHOLMOD on one Newton system (plain program,
# CSV; docs/performance.md, "Linear solvers").
if(NOT "mechanics" IN_LIST GRANULAR_SKIP)
  add_executable(bench_solvers solvers/main.cpp)
  target_link_libraries(bench_solvers PRIVATE granular_mechanics granular_core)
endif()
# CPU time of the conduction solve and the g(r) pair histogram at growing N (plain program, CSV).
if(NOT "transport" IN_LIST GRANULAR_SKIP)
  add_executable(bench_transport transport/main.cpp)
  target_link_libraries(bench_transport PRIVATE granular_transport)
endif()
# Cost of elastic_moduli (time, peak memory) on compacted packings (plain program, CSV; docs/moduli.md).
if(NOT "mechanics" IN_LIST GRANULAR_SKIP)
  add_executable(bench_moduli moduli/main.cpp)
  target_link_libraries(bench_moduli PRIVATE granular_mechanics granular_core)
endif()
# The local error of one strain increment against a fine path, and its candidate estimates (CSV).
if(NOT "deform" IN_LIST GRANULAR_SKIP)
  add_executable(bench_increment_error increment_error/main.cpp)
  target_link_libraries(bench_increment_error PRIVATE granular_deform granular_core)
endif()
