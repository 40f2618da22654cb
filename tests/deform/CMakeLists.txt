# deform (issue 4). test_deform: run-file layout and options (unit, no engine); test_deform_physics:
# the physics on small seeded packings generated on the fly (label "physics": Release only, not
# part of the sanitizer run). Both together take < 3 min on 2 cores in Release.
granular_test(test_deform test_run_file.cpp)
target_link_libraries(test_deform PRIVATE granular_deform)

add_executable(test_deform_physics test_deform_physics.cpp)
target_link_libraries(test_deform_physics PRIVATE granular_deform GTest::gtest_main)
gtest_discover_tests(test_deform_physics DISCOVERY_TIMEOUT 60 PROPERTIES LABELS physics TIMEOUT 900)
