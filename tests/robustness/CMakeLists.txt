# Robustness (issue 8). make_dense: stand-in for `compact` used by the pytest files of this folder
# until the tool is built (conftest.py prefers the real tool). The pytest files themselves run
# from `make test` (pytest tests/robustness), not from ctest.
add_executable(make_dense make_dense.cpp)
target_link_libraries(make_dense PRIVATE granular_mechanics granular_core)
