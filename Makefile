# gearcore: `make reproduce` (the seed's study on the built-in preset) and `make test`.
# Both install what is missing: Debian packages, a local .venv, the package itself.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
APT_PACKAGES := libsundials-dev libeigen3-dev libgtest-dev
SOURCES := $(shell find cpp bindings python -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.py' -o -name '*.toml' \) 2>/dev/null) CMakeLists.txt pyproject.toml
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
# pytest worker processes (pytest-xdist; idle workers take tests queued on busy ones); 0 runs the
# suite in this process
PYTEST_JOBS ?= $(JOBS)
# The extension's CMake build, kept between runs (incremental) and shared with the GoogleTest suite,
# so that the core library is compiled once.
PYBUILD := build/python
# No build isolation: the build requirements live in the .venv, so that the include paths (and with
# them the objects in $(PYBUILD)) stay the same from one install to the next.
PIP_INSTALL = CMAKE_BUILD_PARALLEL_LEVEL=$(JOBS) GEARCORE_WARNINGS_AS_ERRORS=$(WERROR) \
  $(PY) -m pip install -q --no-build-isolation -C build-dir=$(PYBUILD)
OUT ?= results
# WERROR=ON (CI: .ci/run) turns compiler warnings into errors in every build below.
WERROR ?= OFF

.PHONY: all deps venv install test test-slow cpp-test py-test reproduce bench sanitize docs clean

all: install

# Debian packages, installed only when one is missing (apt-get update first on a fresh machine).
deps: .stamps/deps
.stamps/deps:
	@missing=""; for p in $(APT_PACKAGES) cmake g++; do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi
	@mkdir -p .stamps && touch $@

venv: .stamps/build-requires
$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

# pyproject.toml's build requirements, and those the build backend adds (cmake, ninja where missing)
.stamps/build-requires: pyproject.toml | $(VENV)/bin/python
	$(PY) -c "import subprocess, sys, tomllib; \
	  reqs = tomllib.load(open('pyproject.toml', 'rb'))['build-system']['requires']; \
	  subprocess.check_call([sys.executable, '-m', 'pip', 'install', '-q', *reqs])"
	$(PY) -c "import subprocess, sys; from scikit_build_core.build import get_requires_for_build_wheel; \
	  reqs = get_requires_for_build_wheel(); \
	  reqs and subprocess.check_call([sys.executable, '-m', 'pip', 'install', '-q', *reqs])"
	@mkdir -p .stamps && touch $@

install: .stamps/install
.stamps/install: .stamps/deps .stamps/build-requires $(SOURCES)
	$(PIP_INSTALL) ".[test]"
	@mkdir -p .stamps && touch $@

# The GoogleTest suite, built in the extension's build tree against the core library already there,
# with the cmake and ctest that pip's build configured that tree with.
PYBUILD_TOOL = $$(sed -n 's/^CMAKE_$(1):INTERNAL=//p' $(PYBUILD)/CMakeCache.txt)
cpp-test: install
	$(call PYBUILD_TOOL,COMMAND) -S . -B $(PYBUILD) -DGEARCORE_BUILD_TESTS=ON -DGEARCORE_WARNINGS_AS_ERRORS=$(WERROR) >/dev/null
	$(call PYBUILD_TOOL,COMMAND) --build $(PYBUILD) -j $(JOBS) --target gearcore_tests
	ctest=$(call PYBUILD_TOOL,CTEST_COMMAND); cd $(PYBUILD) && $$ctest --output-on-failure -j $(JOBS)

# `make test` leaves out the tests marked slow (whole diagnoses of many records, studies of a
# statistic over many draws): `make test-slow` runs them, and CI runs both.
py-test: install
	$(PY) -m pytest -q -n $(PYTEST_JOBS) --dist worksteal -m "not slow" tests/python

test-slow: install
	$(PY) -m pytest -q -n $(PYTEST_JOBS) --dist worksteal -m slow tests/python

test: cpp-test py-test

# Memory and undefined-behaviour checks of the core and its GoogleTest suite.
sanitize: .stamps/deps
	cmake -S . -B build/sanitize -DGEARCORE_BUILD_TESTS=ON -DGEARCORE_BUILD_PYTHON=OFF -DGEARCORE_SANITIZE=ON -DGEARCORE_WARNINGS_AS_ERRORS=$(WERROR) -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
	cmake --build build/sanitize -j $(JOBS)
	cd build/sanitize && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS)

reproduce: install
	$(VENV)/bin/gearcore reproduce --out $(OUT)

bench: install .stamps/deps
	cmake -S . -B build/bench -DGEARCORE_BUILD_BENCH=ON -DGEARCORE_BUILD_PYTHON=OFF -DGEARCORE_WARNINGS_AS_ERRORS=$(WERROR) -DCMAKE_BUILD_TYPE=Release >/dev/null
	cmake --build build/bench -j $(JOBS) --target gearcore_bench
	$(PIP_INSTALL) ".[bench]"
	$(PY) bench/run_bench.py --bench-binary build/bench/gearcore_bench --out bench/results.md

# The documentation site (Sphinx + MyST, API reference, executed example gallery) into build/docs/html;
# warnings are errors. Installs the `docs` extra's packages into the .venv when Sphinx is missing
# (without building the package again).
DOCS_OUT ?= build/docs
docs: install
	@$(PY) -c "import sphinx, myst_parser, sphinx_gallery" 2>/dev/null || $(PY) -c "import subprocess, sys, tomllib; \
	  deps = tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['docs']; \
	  subprocess.check_call([sys.executable, '-m', 'pip', 'install', '-q', *deps])"
	rm -rf docs/auto_examples docs/api/generated docs/sg_execution_times.rst $(DOCS_OUT)
	MPLBACKEND=agg $(PY) -m sphinx -b html -W --keep-going -q -d $(DOCS_OUT)/doctrees docs $(DOCS_OUT)/html

clean:
	rm -rf build .stamps
