# Robustness (issue 8). make_dense: stand-in for `compact` used by the pytest files of this folder
# until the tool is built (conftest.py prefers the real tool). The pytest files themselves run
# from `make test` (pytest tests/robustness), not from ctest.
add_executable(make_dense make_dense.cpp)
target_link_libraries(make_dense PRIVATE granular_mechanics granular_core)

# Conditioning near jamming (issue 8): zero modes of K and the iterative solvers on a barely rigid
# 3D packing made on the fly (label unit: in make test and make sanitize; ~N s Release).
granular_test(test_conditioning test_conditioning.cpp)
target_link_libraries(test_conditioning PRIVATE granular_mechanics granular_core)

# The solvers print nothing (CHOLMOD's warnings broke the tools' one-line stderr contract).
granular_test(test_quiet_solvers test_quiet_solvers.cpp)
target_link_libraries(test_quiet_solvers PRIVATE granular_mechanics granular_core)
