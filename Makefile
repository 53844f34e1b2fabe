# lizard-mj: every target starts from nothing but python3 (>= 3.11) and the package registry.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= results

.PHONY: setup lock run test test-fast bench results learn lint format clean

## setup installs exactly requirements.lock (versions and hashes), then this package on top
## without resolving anything again; the lock is made from pyproject.toml by `make lock`.
$(STAMP): pyproject.toml requirements.lock
	$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "python3 >= 3.11 is required"'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

setup: $(STAMP)

## Re-solve requirements.lock from pyproject.toml (the pins it holds are kept where they still
## fit; `make lock UPGRADE=1` takes the newest releases). Needs pip-tools, installed here.
## A constraints file of pip's configuration (releases a machine caps) binds the lock too; a
## folder of local wheels (PIP_FIND_LINKS) does not feed it: the lock is the registry's.
UPGRADE ?=
lock: setup
	$(BIN)/python -m pip install --quiet 'pip-tools>=7.4'
	PIP_FIND_LINKS= CUSTOM_COMPILE_COMMAND="make lock" $(BIN)/pip-compile --quiet --extra test \
	  --generate-hashes --allow-unsafe --strip-extras --no-emit-index-url --no-emit-find-links \
	  $(foreach c,$(shell $(BIN)/pip config get global.constraint 2>/dev/null),--constraint $(c)) \
	  $(if $(UPGRADE),--upgrade) -o requirements.lock pyproject.toml

## The main job: every study of the paper and $(OUT)/report.md beside the paper's numbers:
## the three-link model (section 2, Figs 5-6), the authors' gait on the 33-DOF model (Table 5,
## Fig 12), the CMA-ES torque-minimising gait (Eq 21) and the Fig 10 / Fig 13 sweeps.
## Quick by default (about 5 minutes on 2 cores); `make run QUICK=` runs the full study.
QUICK ?= --quick
run: setup
	$(BIN)/lizard-mj reproduce --out $(OUT) $(QUICK)

test: setup
	$(BIN)/ruff check lizard_mj tests experiments
	$(BIN)/ruff format --check lizard_mj tests experiments
	$(BIN)/python -m pytest -q

## The fast lane for development: the tests not marked slow.
test-fast: setup
	$(BIN)/python -m pytest -q -m "not slow"

## Timings (bench.json) and docs/performance.md, from one run.
bench: setup
	$(BIN)/python experiments/bench.py

## The full study (~30 min on 2 cores), published as docs/results.md with its figures.
results: setup
	$(BIN)/lizard-mj reproduce --out $(OUT)/full --docs docs \
	  $(if $(wildcard docs/crosscheck/crosscheck.json),--crosscheck docs/crosscheck/crosscheck.json)

## The learning study (3 seeds of PPO on `undulate`, ~40 min on 2 cores): its section of
## docs/results.md, which `make results` keeps.
learn: setup
	$(BIN)/python experiments/learning_study.py --out $(OUT)/learn --docs docs

lint: setup
	$(BIN)/ruff check lizard_mj tests experiments
	$(BIN)/ruff format --check lizard_mj tests experiments

format: setup
	$(BIN)/ruff format lizard_mj tests experiments

clean:
	rm -rf $(VENV) results bench.json
