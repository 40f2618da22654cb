add_executable(pack main.cpp)
target_link_libraries(pack PRIVATE granular_core)
