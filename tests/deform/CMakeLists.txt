# deform. test_deform: run-file layout and options (unit, no engine); test_deform_physics: the
# physics on small seeded packings generated on the fly. Every test of both runs in `make test`;
# test_deform_physics has the label `engine` (Release only: `make sanitize` runs label `unit`).
# None is long enough to leave out. On one core the longest take 55 s
# (FrictionDilatancyStrengthAndCoordination), 39 s (RigidRotationChangesNoInvariant), 35 s and 31 s
# (the loose/dense triaxial ensembles) and 25 s (RotationAgainstTheEnsembleScatter); all 17 together
# about 4 min (`ctest -R DeformPhysics` prints each one's time).
granular_test(test_deform test_run_file.cpp test_increment_control.cpp)
target_link_libraries(test_deform PRIVATE granular_deform)

add_executable(test_deform_physics test_deform_physics.cpp)
target_link_libraries(test_deform_physics PRIVATE granular_deform GTest::gtest_main)
# One BLAS thread: CHOLMOD's supernodal factorisation rounds differently with more, and these runs
# follow round-off into different rearrangements (measured with 2 OpenBLAS threads: the mu_prep = 0.3
# packing of seed 1 jams at phi 0.5471 instead of 0.5396 and consolidates to 0.5619, failing the
# 0.005 limit; the dense triaxial run of LooseContracts stalls before 5 %). The values in the tests'
# comments are for one thread.
gtest_discover_tests(test_deform_physics DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS engine TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")

# Adaptive increments in runs of 48 spheres (landing, undo and redo, resume); label `engine`.
add_executable(test_adaptive_increments test_adaptive_increments.cpp)
target_link_libraries(test_adaptive_increments PRIVATE granular_deform GTest::gtest_main)
gtest_discover_tests(test_adaptive_increments DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS engine TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")
