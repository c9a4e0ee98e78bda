# flexjoint_gen: the README's two commands are `make demo` and `make test`.
# PYTHON: the first of python3.13 .. python3.11, python3 that is >= 3.11 (or pass PYTHON=/path/to/python).
PYTHON ?= $(shell for p in python3.13 python3.12 python3.11 python3; do \
	  command -v $$p >/dev/null 2>&1 && $$p -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null \
	  && echo $$p && break; done)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
BENCH_VENV := .venv-bench
BENCH_STAMP := $(BENCH_VENV)/.installed
ROBOTS := $(wildcard robots/*.toml)

.PHONY: demo test test-fast check lint generate bench clean

$(STAMP): pyproject.toml
	@test -n "$(PYTHON)" || { echo "no Python >= 3.11 found: install one or run make PYTHON=/path/to/python3.11"; exit 2; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e .
	touch $(STAMP)

$(TEST_STAMP): $(STAMP) pyproject.toml
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(TEST_STAMP)

# the bench extra's peers (bench/bench_dynamics_peers.py) pin a Pinocchio that clashes with the test extra's
$(BENCH_STAMP): pyproject.toml
	@test -n "$(PYTHON)" || { echo "no Python >= 3.11 found: install one or run make PYTHON=/path/to/python3.11"; exit 2; }
	test -x $(BENCH_VENV)/bin/python || $(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(BENCH_VENV)/bin/python -m pip install --quiet -e '.[bench]'
	touch $(BENCH_STAMP)

demo: $(STAMP)
	$(PY) -m flexjoint_gen.cli.demo --out out

# pytest-xdist: one worker per core; --dist loadfile keeps a test module on one worker, so its module fixtures
# (C exports, identification logs, sweeps) are built once (tests/conftest.py: the workers share one cache)
XDIST := -n auto --dist loadfile

test: $(TEST_STAMP) check lint
	$(PY) -m pytest -q $(XDIST)

test-fast: $(TEST_STAMP)
	$(PY) -m pytest -q -m "not slow" $(XDIST)

lint: $(TEST_STAMP)
	$(VENV)/bin/ruff check flexjoint_gen tests bench examples

check: $(STAMP)
	$(VENV)/bin/flexjoint-gen check $(ROBOTS) -o generated

generate: $(STAMP)
	$(VENV)/bin/flexjoint-gen generate $(ROBOTS) -o generated

bench: $(TEST_STAMP) $(BENCH_STAMP)
	$(PY) bench/write_benchmarks.py

clean:
	rm -rf out build dist *.egg-info
