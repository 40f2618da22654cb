# Robustness. The pytest files of this folder run the real tools from `make test`
# (pytest tests/robustness), not from ctest.

# Conditioning near jamming (docs/robustness.md): zero modes of K and the iterative solvers on a
# barely rigid 3D packing made on the fly (label unit: in make test and make sanitize; ~N s
# Release).
granular_test(test_conditioning test_conditioning.cpp)
target_link_libraries(test_conditioning PRIVATE granular_mechanics granular_core)

# The solvers print nothing (CHOLMOD's warnings broke the tools' one-line stderr contract).
granular_test(test_quiet_solvers test_quiet_solvers.cpp)
target_link_libraries(test_quiet_solvers PRIVATE granular_mechanics granular_core)
