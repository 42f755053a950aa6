# The two commands of the README:  `make demo`  and  `make check`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= runs/demo

.PHONY: demo check lint test clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Create the venv, install stepstone, and run the main job: the full stack (estimator on
# the robot's noisy sensors, camera map, footstep planner, library gaits, GVMPC) on a
# random course with the paper's 7-18 cm gaps (course 300, one it crosses; the campaign
# figures of the README say how often it does).
demo: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	$(BIN)/stepstone run --controller gvmpc --terrain random --seed 300 \
		--duration 30 --out $(OUT) --overwrite

# Install the development extras and run the whole check suite.
check: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/pytest

clean:
	rm -rf $(VENV) runs .mypy_cache .ruff_cache .pytest_cache
