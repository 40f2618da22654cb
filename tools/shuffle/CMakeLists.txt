add_executable(shuffle main.cpp)
target_link_libraries(shuffle PRIVATE granular_core)
