# SPDX-License-Identifier: MIT
# The two commands of the README:   make demo    make test
# Both install what is missing (Debian packages when root, a project-local venv), then build.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
BUILD  := build
APT_PACKAGES := cmake g++ make libeigen3-dev
PY_BUILD_DEPS := "setuptools>=70" wheel "cffi>=1.15"

LIB_SOURCES := $(wildcard libtvid/src/*.c libtvid/src/*.h libtvid/include/tvid/*.h)
PKG_SOURCES := $(LIB_SOURCES) $(wildcard host_tools/reference/*.cpp host_tools/reference/*.h) \
               host_tools/tvid/_build.py host_tools/tvid/_cdef.h host_tools/pyproject.toml host_tools/setup.py

.PHONY: demo test test-c test-python test-hil bench deps build clean

demo: $(VENV)/.installed
	$(VENV)/bin/tvid demo --out-dir out/demo

test: test-c test-python test-hil

test-c: build
	ctest --test-dir $(BUILD) --output-on-failure --no-tests=error

# pytest's exit 5 (no test collected) is a failure too: it exits non-zero like any other.
test-python: $(VENV)/.installed build
	$(PY) -m pytest tests/python

# HIL over real SocketCAN: natively where vcan exists, else inside a throwaway VM.
test-hil: $(VENV)/.installed build
	@if [ -f tests/hil/run_hil.py ]; then $(PY) tests/hil/run_hil.py --build-dir $(BUILD); \
	else echo "tests/hil/run_hil.py missing: HIL tests cannot run"; exit 1; fi

bench: $(VENV)/.installed build
	$(VENV)/bin/tvid bench --build-dir $(BUILD)

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j2

deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	  else echo "missing Debian packages:$$missing (run: sudo apt-get install$$missing)"; exit 1; fi; \
	fi

$(VENV)/.venv-ok:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip $(PY_BUILD_DEPS)
	touch $@

# Editable install: Python edits are live; C/C++ edits re-run this rule (compiles the cffi modules).
$(VENV)/.installed: $(VENV)/.venv-ok $(PKG_SOURCES) | deps
	$(PY) -m pip install -q --no-build-isolation -e "./host_tools[test]"
	rm -rf host_tools/build host_tools/tvid.egg-info
	touch $@

clean:
	rm -rf $(BUILD) out host_tools/build host_tools/tvid.egg-info host_tools/tvid/*.so
