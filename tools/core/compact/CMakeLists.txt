# granular_compact_file: what compact writes beside the state (the compaction history, the
# run's counters) and its checkpoint cursor, read back by --resume; and the elastic moduli's
# series, which deform --moduli writes too.
add_library(granular_compact_file STATIC src/compact_file.cpp src/moduli_series.cpp)
target_include_directories(granular_compact_file PUBLIC include)
target_link_libraries(granular_compact_file PUBLIC granular_core granular_mechanics)
target_compile_options(granular_compact_file PRIVATE -Wall -Wextra)
