add_executable(deform main.cpp)
target_link_libraries(deform PRIVATE granular_deform nlohmann_json::nlohmann_json)
