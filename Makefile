# lizard-mj: every target starts from nothing but python3 (>= 3.11) and the package registry.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= results

.PHONY: setup run test bench lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "python3 >= 3.11 is required"'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

## The main job: the three-link study (paper section 2, Figs 5-6) for all five variants, then
## the 33-DOF biomechanical model on the authors' published gait (sections 3-4, Table 5, Fig 12).
run: setup
	$(BIN)/lizard-mj theory --variant all --out $(OUT)/theory
	$(BIN)/lizard-mj gait --preset authors --out $(OUT)/gait

test: setup
	$(BIN)/ruff check lizard_mj tests experiments
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/python experiments/bench.py

lint: setup
	$(BIN)/ruff check lizard_mj tests experiments

clean:
	rm -rf $(VENV) results bench.json
