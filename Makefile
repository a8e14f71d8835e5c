# gripwalk: `make demo` and `make test` work from a fresh clone with only Python, pip and make.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out

.PHONY: demo test coverage lint bench robots gaits install native docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test,dev,dask,docs,terrain,compiled]"
	@# the compiled Euler step (1-2 minutes, cached); else the first native run compiles it
	$(BIN)/python -m gripwalk.engine.native build || echo "warning: the native kernel did not build; gripwalk will use its Python loop"
	touch $(STAMP)

install: $(STAMP)

# rebuild the native kernel (after editing gripwalk/engine/native/step.cpp)
native: $(STAMP)
	$(BIN)/python -m gripwalk.engine.native build

demo: $(STAMP)
	$(BIN)/gripwalk reproduce --out $(OUT)
	$(BIN)/gripwalk optimize --preset comparison-2-T1 --brief --out $(OUT)/gait_T1.toml

# the suite on every CPU (pytest-xdist; `.venv/bin/python -m pytest` runs it in one process)
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto

# the documentation site into site/, warnings as errors, the notebooks executed
# (GRIPWALK_QUICK=1 make docs: their short horizons; tests/test_docs.py builds it unexecuted)
docs: $(STAMP)
	GRIPWALK_DOCS_EXECUTE=true MPLBACKEND=Agg NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# the suite's branch coverage of gripwalk/ (a table in the terminal, coverage.json)
coverage: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --cov --cov-report=term --cov-report=json

lint: $(STAMP)
	$(BIN)/ruff check gripwalk tests robot_description benchmarks scripts
	$(BIN)/ruff format --check gripwalk tests robot_description benchmarks scripts

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[bench]"
	$(BIN)/python benchmarks/run.py

# every quadruped of example-robot-data from its URDF alone (issue 34)
robots: $(STAMP)
	$(BIN)/python benchmarks/robots.py

# issue 33's headline targets: the swing shape optimised (about an hour on 2 cores)
gaits: $(STAMP)
	$(BIN)/python benchmarks/gaits.py

clean:
	rm -rf $(VENV) $(OUT) build site *.egg-info
