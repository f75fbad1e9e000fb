# SPDX-License-Identifier: MIT
# The two commands of the README:   make demo    make test
# Both install what is missing (Debian packages when root, a project-local venv), then build.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
BUILD  := build
APT_PACKAGES := cmake g++ make libeigen3-dev
PY_BUILD_DEPS := "setuptools>=77" wheel "cffi>=1.15"

LIB_SOURCES := $(wildcard libtvid/src/*.c libtvid/src/*.h libtvid/include/tvid/*.h)
PKG_SOURCES := $(LIB_SOURCES) $(wildcard host_tools/simcore/*.c host_tools/simcore/*.h) \
               host_tools/tvid/sim/_build.py host_tools/tvid/lib/_build.py host_tools/tvid/lib/_cdef.h \
               host_tools/tvid/lib/tvid_py.c host_tools/tvid/lib/tvid_py.h host_tools/pyproject.toml host_tools/setup.py

.PHONY: demo test check test-c test-python test-hil test-python-assure bench deps deps-browser build clean
.PHONY: assure misra tidy coverage sanitize valgrind fuzz fuzz-long target target-m3 target-cost deps-assure

# The offline demo, then the same run plant -> bus -> tvid-fw -> back: over vcan0 where it
# exists (SocketCAN), else over the candump pipe; every frame is logged to out/demo/hil.log.
demo: $(VENV)/.installed build
	$(VENV)/bin/tvid demo --out-dir out/demo
	@bus=pipe; if ip link show vcan0 >/dev/null 2>&1; then bus=vcan0; fi; \
	echo "tvid hil --bus $$bus"; \
	$(VENV)/bin/tvid hil --bus $$bus --fw $(BUILD)/firmware_sim/tvid-fw --run-in 10 --seed 1 --sigma \
	    --log out/demo/hil.log --no-progress

# The HIL VM runs beside the pytest suite and the assurance stages: it holds about one core for
# ten minutes, much of it in emulated syscalls, and shares no file with them. -O keeps each
# stage's output in one piece (the VM's appears when it ends); assure runs its stages in order.
# Its Debian packages are installed first: the VM's runner installs its own meanwhile, and two
# apt-get runs at once fail on dpkg's lock (so are the lab's, deps-browser).
test: test-c deps-assure deps-browser
	$(MAKE) --no-print-directory -j2 -O test-hil test-python-assure

test-python-assure: test-python
	$(MAKE) --no-print-directory -j1 assure

# Then the library with every build option off (the README's options for a smaller image: no
# CAN codec and bus node, no scale-free detectors, uncertainty or UD form): it must build
# warning-free and pass its tests, which check that each option left out is rejected.
MIN_OPTIONS := -DTVID_CAN=OFF -DTVID_SCALE_FREE=OFF -DTVID_SIGMA=OFF -DTVID_RLS_UD=OFF -DTVID_INNOV=OFF
test-c: build
	ctest --test-dir $(BUILD) --output-on-failure --no-tests=error
	cmake -S . -B $(BUILD)-min -DCMAKE_BUILD_TYPE=Release $(MIN_OPTIONS)
	cmake --build $(BUILD)-min -j2
	ctest --test-dir $(BUILD)-min --output-on-failure --no-tests=error

# The quick loop for everyday changes (README): build, the C tests, and the Python tests less
# those marked slow (tests/python/pytest.ini: cohorts, tunes, full HIL runs, the documents'
# tables). `make test` runs them all, and the rest.
check: $(VENV)/.installed build
	ctest --test-dir $(BUILD) --output-on-failure --no-tests=error -j2
	$(PY) -m pytest tests/python -m "not slow" -q

# pytest's exit 5 (no test collected) is a failure too: it exits non-zero like any other.
# The lab's browser test needs Debian's chromium (deps-browser).
test-python: $(VENV)/.installed build deps-browser
	$(PY) -m pytest tests/python

# HIL over real SocketCAN: natively where vcan exists, else inside a throwaway VM.
test-hil: $(VENV)/.installed build
	@if [ -f tests/hil/run_hil.py ]; then $(PY) tests/hil/run_hil.py --build-dir $(BUILD); \
	else echo "tests/hil/run_hil.py missing: HIL tests cannot run"; exit 1; fi

bench: $(VENV)/.installed build
	$(VENV)/bin/tvid bench --build-dir $(BUILD)

# ---------------------------------------------------------------------------------------------
# The studies (studies/README.md): the research scripts whose output a document quotes, apart
# from the product. `make studies` runs each as its document names it and prints what it
# prints; `make study-NAME` runs one; each NAME_ARGS overrides its arguments. `make docs-check`
# runs the tests that hold the documents to the commands (a `tvid tune` of about 2 min inside).
STUDIES := atan_poly tl_spread detectability fa_per_hour participant_spread task_spread iv_study forgetting_study innovation_lead
TUNED   := out/tune/tuned.json
atan_poly_ARGS          :=
tl_spread_ARGS          :=
iv_study_ARGS           :=
innovation_lead_ARGS    :=
# The candidates libtvid implements beside the plain IV; empty: every candidate (about 10 min).
forgetting_study_ARGS   := --only IV,IV/hold,IV/bstB.98,IV/bstB.98/hold
.PHONY: studies docs-check $(addprefix study-,$(STUDIES))

studies: $(addprefix study-,$(STUDIES))

docs-check: $(VENV)/.installed
	$(PY) -m pytest tests/python/test_docs.py tests/python/test_studies.py

study-atan_poly study-tl_spread study-iv_study study-forgetting_study study-innovation_lead: study-%: $(VENV)/.installed
	$(PY) studies/$*.py $($*_ARGS)

# EXPERIMENT.md: on the paper's RLS-ARX and on the bias-free IV.
study-detectability: $(VENV)/.installed
	$(PY) studies/detectability.py --estimator arx
	$(PY) studies/detectability.py --estimator iv

# EXPERIMENT.md: the tuned detectors of `tvid tune` (tuned.json, written when missing; its
# tables go to out/tune/tune.md, what it prints to out/tune/tune.log).
study-fa_per_hour: $(TUNED)
	$(PY) studies/fa_per_hour.py --settings $(TUNED)
	$(PY) studies/fa_per_hour.py --settings $(TUNED) --gate-twins

$(TUNED): $(VENV)/.installed
	mkdir -p $(dir $@)
	$(VENV)/bin/tvid tune --out-dir $(dir $@) --no-reports --no-plots --no-progress > $(dir $@)tune.log

# docs/PARTICIPANTS.md: the statistic reconciled, the chosen high-drift spec (the human-like one
# until issue 21; 16 TI runs per participant), and the cohorts checked on seeds 1, 3, 4.
study-participant_spread: $(VENV)/.installed
	$(PY) studies/participant_spread.py --reconcile --seeds 60
	$(PY) studies/participant_spread.py --spec high-drift --reference 16
	$(PY) studies/participant_spread.py --seed 1 --spec stationary --spec high-drift --spec mixed
	$(PY) studies/participant_spread.py --seed 3
	$(PY) studies/participant_spread.py --seed 4

# docs/PARTICIPANTS.md, "Calibrated on the data set's task": the human-like cohort on the
# published data set's task beside issue 21's human figures, and the calibration trials.
study-task_spread: $(VENV)/.installed
	$(PY) studies/task_spread.py
	$(PY) studies/task_spread.py --candidates
	$(PY) studies/task_spread.py --paper-task

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j2

deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	  else echo "missing Debian packages:$$missing (run: sudo apt-get install$$missing)"; exit 1; fi; \
	fi

# Debian's chromium for the lab's browser test (tests/python/test_lab_browser.py), installed like
# `deps` when root; otherwise a note: that test then skips outside CI and fails under CI.
BROWSER_APT := chromium
deps-browser:
	@missing=""; for p in $(BROWSER_APT); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	  else echo "missing Debian packages:$$missing (the lab's browser test needs them: sudo apt-get install$$missing)"; fi; \
	fi

# The lock (exact versions the pins and documents were recorded with) for every install.
LOCK := host_tools/constraints.txt

$(VENV)/.venv-ok: $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade -c $(LOCK) pip $(PY_BUILD_DEPS)
	touch $@

# Editable install (the lab extra and playwright included; playwright drives Debian's chromium,
# it downloads no browser): Python edits are live; C/C++ edits re-run this rule (compiles the cffi modules).
$(VENV)/.installed: $(VENV)/.venv-ok $(PKG_SOURCES) | deps
	PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 $(PY) -m pip install -q --no-build-isolation -c $(LOCK) -e "./host_tools[test,dist,lab]"
	rm -rf host_tools/build host_tools/tvid.egg-info
	touch $@

clean:
	rm -rf $(BUILD) $(BUILD)-min $(BUILD)-nocan out host_tools/build host_tools/tvid.egg-info host_tools/tvid/lib/*.so host_tools/tvid/sim/*.so
	rm -rf build-analysis build-cov build-asan build-valgrind build-fuzz build-m4f build-m3

# ---------------------------------------------------------------------------------------------
# Embedded assurance (ASSURANCE.md): part of `make test`; each target also runs on its own.
# Each installs the Debian packages it needs when missing (as root), like `deps` does.
ASSURE_APT := cppcheck clang clang-tidy libclang-rt-dev gcovr valgrind gcc-arm-none-eabi libnewlib-arm-none-eabi \
              qemu-system-arm
FUZZ_SECONDS ?= 20
FUZZ_LONG_SECONDS ?= 600
# The C test suite on the emulated core, all of it but what cannot hold there (ASSURANCE.md):
# oracles that need long double wider than double, which it is not on Arm EABI: test_d2c's, and
# the exact reference of detect_f64's long run (its 1e-16 re-sum check fails under qemu;
# detect_f32's float samples sum exactly in double). Not a matter of time.
TARGET_CTEST_EXCLUDE := ^(d2c_f64|d2c_f32|detect_f64)$$

assure: misra tidy coverage sanitize valgrind fuzz target target-m3 target-cost

deps-assure: deps
	@missing=""; for p in $(ASSURE_APT); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	  else echo "missing Debian packages:$$missing (run: sudo apt-get install$$missing)"; exit 1; fi; \
	fi

# MISRA C:2012 (cppcheck's addon) and clang-tidy on libtvid with the build's own flags.
misra: deps-assure
	python3 tools/static_analysis.py misra --build-dir build-analysis

tidy: deps-assure
	python3 tools/static_analysis.py tidy --build-dir build-analysis

# 100 % of lines, >= 95 % of branches of libtvid from the C test suite (gcovr; fails below).
coverage: deps-assure
	tools/coverage.sh build-cov

# The C tests and the pytest suite (tools/sanitize.sh says what it leaves out) under ASan + UBSan.
sanitize: deps-assure $(VENV)/.installed
	tools/sanitize.sh build-asan

# The C tests under valgrind memcheck.
valgrind: deps-assure
	tools/valgrind.sh build-valgrind

# libFuzzer harnesses from the committed seed corpus: a short bounded run, and a long one.
fuzz: deps-assure
	tools/fuzz.sh $(FUZZ_SECONDS) build-fuzz

fuzz-long: deps-assure
	tools/fuzz.sh $(FUZZ_LONG_SECONDS) build-fuzz

# libtvid on an emulated Cortex-M4F (qemu mps2-an386, semihosting): the C tests, the recorded
# run against the host's float and double builds, the cost image.
target: deps-assure $(VENV)/.installed
	cmake -S . -B build-m4f --toolchain cmake/arm-none-eabi.cmake -DTVID_ARM_CPU=cortex-m4f \
	      -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTVID_HOST_PYTHON=$(abspath $(PY)) >/dev/null
	cmake --build build-m4f -j2
	ctest --test-dir build-m4f --output-on-failure --no-tests=error -j2 -E '$(TARGET_CTEST_EXCLUDE)'

# Cortex-M3, soft float: everything compiles clean (double and float); the target run on mps2-an385.
target-m3: deps-assure $(VENV)/.installed
	cmake -S . -B build-m3 --toolchain cmake/arm-none-eabi.cmake -DTVID_ARM_CPU=cortex-m3 \
	      -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTVID_HOST_PYTHON=$(abspath $(PY)) >/dev/null
	cmake --build build-m3 -j2
	ctest --test-dir build-m3 --output-on-failure --no-tests=error -R '^target_run_'

# Instructions per pipeline step, flash, RAM, stack, instance sizes on the M4F: one table.
target-cost: target
	python3 tools/target_cost.py --build-dir build-m4f --json build-m4f/cost.json
	python3 tools/check_doc_figures.py cost build-m4f/cost.json ASSURANCE.md
	python3 tools/cost_table.py build-m4f/cost.json ASSURANCE.md

