# Transport physics: lattices against closed forms, Kirchhoff, bounds, laws, rdf. (Their kernels'
# timings are a benchmark: bench/transport.sh.)
granular_test(test_transport test_resistance.cpp test_conduction.cpp test_rdf.cpp)
target_link_libraries(test_transport PRIVATE granular_transport)

# The tools' library layer over in-memory files (needs the I/O library).
granular_test(test_transport_io test_files.cpp)
target_link_libraries(test_transport_io PRIVATE granular_transport_io)
