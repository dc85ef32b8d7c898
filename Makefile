# The two commands of the README:  make demo  (the main job)  and  make test;  make docs: the site.
# Each creates .venv on first use and installs the project into it.
# make demo BACKEND=native runs the same rows through the native FMUs (the same figures).
PYTHON ?= python3
VENV   ?= .venv
BACKEND ?= python
PY     := $(VENV)/bin/python
HOSM   := $(VENV)/bin/hosm
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast fmus docs bench compatibility clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install -qq -e '.[test,docs]'
	PYTHON=$(abspath $(PY)) bash tools/install_external_masters.sh
	bash tools/install_chromium.sh
	bash tools/install_cross_runners.sh
	touch $@

fmus: $(STAMP)
	$(HOSM) build

# the documentation site into build/docs/html (the FMUs first), warnings as errors
docs: $(STAMP)
	$(PY) tools/build_docs.py --out build/docs

# the demo needs this machine's binaries only; hosm build (make fmus) and the release files
# build every platform
demo: $(STAMP)
	$(HOSM) build --quiet --platforms host
	$(HOSM) reproduce --backend $(BACKEND) --no-build --json out/reproduce.json --figures out

# the tiers and marks: tests/conftest.py. make test runs every test on every core
# (pytest-xdist; one worker per group of tests that share an expensive fixture) and lists the
# 25 slowest; the FMUs come from the FMU cache (hosm/builder/cache.py) when it holds them.
TEST_JOBS ?= auto

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not integration"

test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadgroup --durations=25

# docs/compatibility.md and build/compatibility.json from the importer tests' records (which
# every test run leaves in build/compatibility/) and docs/compatibility/by-hand.toml
compatibility: $(STAMP)
	$(HOSM) compatibility

bench: $(STAMP)
	$(HOSM) bench --backend native --json out/bench.json
	$(PY) -m benchmarks.soak --fmu-steps 1e7
	$(PY) -m benchmarks.soak --backend native --in-process-steps 0 --fmu-steps 1e7
	$(PY) -m benchmarks.native_memory
	$(PY) -m benchmarks.libcosim_speed
	$(PY) -m benchmarks.fmu_calls
	$(PY) -m benchmarks.fmu_core_share
	$(PY) -m benchmarks.core_ablation
	$(PY) -m benchmarks.against_tree .
	$(PY) -m benchmarks.sweep_throughput

clean:
	rm -rf build/*.fmu out .pytest_cache
