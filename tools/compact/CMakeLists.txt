add_executable(compact main.cpp)
target_link_libraries(compact PRIVATE granular_core granular_mechanics nlohmann_json::nlohmann_json)
