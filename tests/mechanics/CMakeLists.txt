# Mechanics: contact laws, stiffness, solvers, the increment, compaction physics.
granular_test(test_mechanics test_contact.cpp test_engine.cpp)
# Thread-count independence of the engine: one BLAS thread, so that CHOLMOD rounds the same.
add_executable(test_threads test_threads.cpp)
target_link_libraries(test_threads PRIVATE granular_mechanics granular_core GTest::gtest_main)
gtest_discover_tests(test_threads DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine ENVIRONMENT "OPENBLAS_NUM_THREADS=1")
target_link_libraries(test_mechanics PRIVATE granular_mechanics granular_core)
# Elastic moduli from the stiffness: lattices' closed forms, the engine's own linear response.
add_executable(test_moduli test_moduli.cpp)
target_link_libraries(test_moduli PRIVATE granular_mechanics granular_core GTest::gtest_main)
gtest_discover_tests(test_moduli DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine ENVIRONMENT "OPENBLAS_NUM_THREADS=1")
# A FIRE region's evaluation against the whole network's (white-box: the engine's own modules).
add_executable(test_fire_region test_fire_region.cpp)
target_include_directories(test_fire_region PRIVATE ${PROJECT_SOURCE_DIR}/tools/core/mechanics/src)
target_link_libraries(test_fire_region PRIVATE granular_mechanics granular_core GTest::gtest_main)
gtest_discover_tests(test_fire_region DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine)
