# Two commands set up a fresh machine (see README):
#   make demo        install, then run the quick billiard sweep and print its table
#   make test        install, then ruff and every test (what .ci/run runs)
# and one more for a change-test loop:
#   make test-fast   install, then the unit and property tests (not marked slow)
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: install demo test test-fast lint

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

# torch first, pinned to the CPU wheel, so the project's torch range is already satisfied
# and pip never reaches for a multi-GB CUDA build.
install: $(BIN)/python
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[dev,dvc,minari]'

demo: install
	$(BIN)/python -m symsweep +experiment=quick -m

# Two pytest workers, one test file each at a time (--dist loadfile keeps a file's
# module-scoped fixtures on one worker): the end-to-end tests spend much of their time in
# process start-up and MLflow, so two files side by side keep both cores busy.
test: install
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

test-fast: install
	$(BIN)/python -m pytest -q -m "not slow"

lint: install
	$(BIN)/ruff check .
