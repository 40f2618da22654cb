# granular_mechanics: contact laws, stiffness assembly, solvers, the quasi-static increment,
# measures and the compaction protocol. The engine's modules are in src/engine/ (docs/architecture.md).
add_library(granular_mechanics STATIC
  src/laws.cpp src/solvers.cpp src/measures.cpp src/rattlers.cpp src/diagnostics.cpp src/options_record.cpp
  src/compact.cpp src/moduli.cpp
  src/increment.cpp
  src/engine/contact_network.cpp src/engine/pair_loop.cpp src/engine/block_pattern.cpp
  src/engine/active_set.cpp src/engine/stiffness_assembly.cpp src/engine/stress_control.cpp
  src/engine/fire.cpp src/engine/fire_region.cpp src/engine/newton.cpp src/engine/substep.cpp)
target_include_directories(granular_mechanics PUBLIC include PRIVATE src)
target_link_libraries(granular_mechanics PUBLIC granular_geometry nlohmann_json::nlohmann_json PRIVATE cholmod)
target_compile_options(granular_mechanics PRIVATE -Wall -Wextra)
