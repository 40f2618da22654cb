# granular_mechanics: contact laws, stiffness assembly, solvers, the quasi-static increment,
# measures and the compaction protocol (issue 3).
add_library(granular_mechanics STATIC src/laws.cpp src/solvers.cpp src/engine.cpp src/measures.cpp src/compact.cpp)
target_include_directories(granular_mechanics PUBLIC include)
target_link_libraries(granular_mechanics PUBLIC granular_geometry PRIVATE cholmod)
target_compile_options(granular_mechanics PRIVATE -Wall -Wextra)
