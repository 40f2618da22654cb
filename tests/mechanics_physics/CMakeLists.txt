# Physics tests of the quasi-static engine: contact laws, stiffness, solvers, lattice
# elasticity, equilibrium, rattlers, compaction. Every expected value is derived in a comment.
# Label `engine`: run by `make test` (everything not labelled `physics`), ~2 min; not by
# `make sanitize` (label `unit`), where the relaxation-solver and compaction tests would take long.
add_executable(test_mechanics_physics
  test_contact_laws.cpp
  test_stiffness.cpp
  test_jacobian.cpp
  test_solvers.cpp
  test_lattice_elasticity.cpp
  test_equilibrium.cpp
  test_compaction_physics.cpp
  test_heavier_masses.cpp
  test_predictor.cpp
  test_fire_time_step.cpp
  triaxial_runs.cpp
  helpers.cpp)
target_link_libraries(test_mechanics_physics PRIVATE granular_mechanics granular_core GTest::gtest_main)
# One BLAS thread, so that CHOLMOD rounds the same (the thread-count test in test_heavier_masses.cpp).
gtest_discover_tests(test_mechanics_physics DISCOVERY_TIMEOUT 60 PROPERTIES LABELS engine TIMEOUT 600
                     ENVIRONMENT "OPENBLAS_NUM_THREADS=1")
