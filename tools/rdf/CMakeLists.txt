add_executable(rdf main.cpp)
target_link_libraries(rdf PRIVATE granular_transport_io nlohmann_json::nlohmann_json)
