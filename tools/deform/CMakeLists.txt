add_executable(deform main.cpp)
target_link_libraries(deform PRIVATE granular_deform granular_compact_file nlohmann_json::nlohmann_json)
