# C++ tests: one GoogleTest executable per library, discovered by ctest.
function(granular_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

granular_test(test_geometry core/test_box.cpp core/test_neighbors.cpp core/test_spatial_order.cpp)
target_link_libraries(test_geometry PRIVATE granular_geometry)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/core/test_io.cpp)
  granular_test(test_core core/test_io.cpp core/test_parameter_codec.cpp core/test_riffle.cpp core/test_pack.cpp
                core/test_fuzz_reader.cpp)
  target_link_libraries(test_core PRIVATE granular_core)
endif()

foreach(part mechanics mechanics_physics deform transport tools robustness)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt AND NOT part IN_LIST GRANULAR_SKIP
     AND NOT (part STREQUAL "mechanics_physics" AND "mechanics" IN_LIST GRANULAR_SKIP))
    add_subdirectory(${part})
  endif()
endforeach()
