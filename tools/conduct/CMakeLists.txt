add_executable(conduct main.cpp)
target_link_libraries(conduct PRIVATE granular_transport_io nlohmann_json::nlohmann_json)
