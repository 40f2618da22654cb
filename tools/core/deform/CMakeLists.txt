# granular_deform: the `deform` run (simple shear, triaxial) over the quasi-static engine, its run
# file layout (observables, snapshots) and exact resume.
add_library(granular_deform STATIC src/deform.cpp src/consolidation.cpp src/run_file.cpp src/increment_control.cpp)
target_include_directories(granular_deform PUBLIC include)
target_link_libraries(granular_deform PUBLIC granular_core granular_mechanics)
target_compile_options(granular_deform PRIVATE -Wall -Wextra)
