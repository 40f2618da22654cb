# Thin entry points. Everything real lives in CMake, Snakemake and scripts/.
#   make          install missing Debian packages, configure, build (Release, -O3)
#   make test     build, then every test (ctest + pytest)
#   make figures  build, then the workflow of PROFILE (quick) on all cores -> results/$(PROFILE)/figures/
#   make bench    benchmarks -> bench/results/
#   make sanitize unit tests under AddressSanitizer + UndefinedBehaviorSanitizer
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3
PYTEST ?= /usr/bin/python3 -m pytest
SNAKEMAKE ?= /usr/bin/snakemake
PROFILE ?= quick
PYTEST_DIRS = $(wildcard tests/golden tests/tools tests/python tests/viz tests/robustness tests/slurm)
# The tests follow CHOLMOD's round-off into their frictional paths, so their expected values are for
# the BLAS under it being Debian's reference one (libblas3, liblapack3: scripts/install-deps.sh core).
# yade, which `make bench` installs, brings OpenBLAS and makes it the system's libblas.so.3, and then
# some of those paths went elsewhere (DeformPhysics.ShortRelaxationIsCutBeforeNewtonTakesOver: 33
# cuts instead of 12 and two sub-steps kept unconverged). The tests load the reference
# BLAS first, whatever the system's alternative is; the tools themselves use the system's.
MULTIARCH := $(shell gcc -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)
TEST_ENV = LD_LIBRARY_PATH=/usr/lib/$(MULTIARCH)/blas:/usr/lib/$(MULTIARCH)/lapack$(if $(LD_LIBRARY_PATH),:$(LD_LIBRARY_PATH))

.PHONY: all deps build test test-physics test-cpp figures bench sanitize lint format clean

all: build

deps:
	@scripts/install-deps.sh core

build: deps
	@cmake -S . -B $(BUILD) $(CMAKE_FLAGS) >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

# `make test` runs every ctest not labelled `physics` (unit tests and the engine's physics suite,
# label `engine`) and every pytest not marked `physics`; no test carries that label or mark, so it
# runs every test (`make test-physics` is for a test too long for it). The workflow test runs the
# whole DAG of the tiny `test` profile with the real tools (about 2 min on 2 cores).
test: build
	@scripts/install-deps.sh test
	cd $(BUILD) && $(TEST_ENV) ctest --output-on-failure -j $(JOBS) -LE physics
	@# one pytest per suite: each has its own conftest.py helpers (same module name)
	@fail=0; for d in $(PYTEST_DIRS); do \
	  echo "== pytest $$d"; \
	  GRANULAR_BIN=$(CURDIR)/$(BUILD)/bin $(TEST_ENV) $(PYTEST) -q -m "not physics" $$d || fail=1; \
	done; exit $$fail

# `make test-physics`: the tests `make test` leaves out, the ctests labelled `physics` and the
# pytests marked `physics` in the suites that use the mark. A selection that finds nothing fails:
# pytest's "no tests collected" (exit 5) in such a suite, and the whole target when no test
# carries the label or the mark.
test-physics: build
	@scripts/install-deps.sh test
	@fail=0; ran=0; \
	n=$$(cd $(BUILD) && ctest -N -L physics | sed -n 's/^Total Tests: //p'); \
	if [ "$${n:-0}" -gt 0 ]; then \
	  ran=1; (cd $(BUILD) && $(TEST_ENV) ctest --output-on-failure -j $(JOBS) -L physics) || fail=1; \
	fi; \
	for d in $(PYTEST_DIRS); do \
	  grep -rqsE --include='*.py' 'mark\.physics|pytestmark.*physics' $$d || continue; \
	  ran=1; echo "== pytest -m physics $$d"; \
	  GRANULAR_BIN=$(CURDIR)/$(BUILD)/bin $(TEST_ENV) $(PYTEST) -q -m physics $$d; rc=$$?; \
	  [ $$rc -eq 0 ] || { [ $$rc -eq 5 ] && echo "test-physics: no test collected in $$d"; fail=1; }; \
	done; \
	if [ $$ran -eq 0 ]; then \
	  echo "test-physics: no test is labelled or marked physics (make test runs every test)" >&2; fail=1; \
	fi; \
	exit $$fail

test-cpp: build
	cd $(BUILD) && $(TEST_ENV) ctest --output-on-failure -j $(JOBS)

figures: build
	@scripts/install-deps.sh figures
	GRANULAR_BIN=$(CURDIR)/$(BUILD)/bin $(SNAKEMAKE) --cores all --configfile config/$(PROFILE).yaml
	@echo "figures: results/$(PROFILE)/figures/ (each profile writes under results/<profile>/)"

bench: build
	@scripts/install-deps.sh bench
	@scripts/bench.sh $(BUILD)

# Debug (assertions on, Eigen's bounds checks on) at -O1, as the ASan manual recommends: at -O0
# Eigen-heavy unit tests run 10-50x slower than Release and the run would not fit into CI.
# halt_on_error/abort_on_error: a finding fails the test that hit it (UBSan does not recover
# either: -fno-sanitize-recover in CMakeLists.txt). Which tests are left out, and why: tests/*/CMakeLists.txt
# (label `unit` only; none is excluded).
SANITIZE_ENV = ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=1:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
sanitize: deps
	@cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-g -O1" -DGRANULAR_SANITIZE=ON -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
	@cmake --build build-asan -j $(JOBS)
	cd build-asan && $(SANITIZE_ENV) $(TEST_ENV) ctest --output-on-failure -j $(JOBS) -L unit

# The style (.clang-format) of every tracked C++ file, and .clang-tidy's checks on the tools' and
# libraries' sources (tools/; compile_commands.json from the build). `make format` rewrites the files.
LINT_JOBS ?= $(JOBS)
lint: build
	@scripts/install-deps.sh lint
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format --dry-run --Werror
	@git ls-files 'tools/*.cpp' | xargs -P $(LINT_JOBS) -n 4 clang-tidy -p $(BUILD) --quiet
format:
	@scripts/install-deps.sh lint
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

clean:
	rm -rf $(BUILD) build-asan
