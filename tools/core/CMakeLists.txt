# granular_core: geometry, state files, neighbour search, CLI. Every tool links it.
configure_file(include/granular/version.hpp.in ${CMAKE_BINARY_DIR}/generated/granular/version.hpp @ONLY)

# granular_geometry: Box, State and the neighbour search (no I/O): what physics libraries need.
add_library(granular_geometry STATIC src/neighbors.cpp src/spatial_order.cpp)
target_include_directories(granular_geometry PUBLIC include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(granular_geometry PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
target_compile_options(granular_geometry PRIVATE -Wall -Wextra)

add_library(granular_core STATIC src/io.cpp src/state_model.cpp src/parameter.cpp src/parameter_codec.cpp src/cli.cpp src/riffle.cpp src/pack.cpp)
target_include_directories(granular_core PUBLIC include ${CMAKE_BINARY_DIR}/generated)
target_include_directories(granular_core PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(granular_core PUBLIC granular_geometry CLI11::CLI11 nlohmann_json::nlohmann_json
                                     PRIVATE ${HDF5_C_LIBRARIES})
target_compile_options(granular_core PRIVATE -Wall -Wextra)

# Physics libraries, each with its own tests, so they build independently.
foreach(part mechanics compact deform transport)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt AND NOT part IN_LIST GRANULAR_SKIP
     AND NOT (part STREQUAL "compact" AND "mechanics" IN_LIST GRANULAR_SKIP))
    add_subdirectory(${part})
  endif()
endforeach()
