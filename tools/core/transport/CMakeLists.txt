# granular_transport: contact resistance laws, the periodic Kirchhoff solve (exact and mean-field
# conductivity) and the radial distribution function. Physics only: no files, no options parsing.
add_library(granular_transport STATIC src/resistance.cpp src/conduction.cpp src/conduct.cpp src/rdf.cpp)
target_include_directories(granular_transport PUBLIC include)
target_link_libraries(granular_transport PUBLIC granular_geometry)
target_compile_options(granular_transport PRIVATE -Wall -Wextra)

# granular_transport_io: the conduct and rdf tools as library functions over in-memory files.
add_library(granular_transport_io STATIC src/files.cpp)
target_link_libraries(granular_transport_io PUBLIC granular_transport granular_core)
target_compile_options(granular_transport_io PRIVATE -Wall -Wextra)
