# Mechanics: contact laws, stiffness, solvers, the increment, compaction physics (issue 3).
granular_test(test_mechanics test_contact.cpp test_engine.cpp)
target_link_libraries(test_mechanics PRIVATE granular_mechanics granular_core)
