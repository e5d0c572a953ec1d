# Everything runs from a local virtual environment that `make` creates on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python

.PHONY: install test bench search figures clean

$(VENV)/.installed: pyproject.toml requirements-lock.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements-lock.txt
	$(PY) -m pip install -q --no-deps -e .
	touch $@

install: $(VENV)/.installed

test: install
	$(PY) -m pytest -q tests

bench: install
	$(PY) -m snake_mjx.bench --out bench.json

# A real default search (hard floor, 32 individuals, 12 generations, T = 4 s): minutes on a CPU,
# seconds per generation on a GPU. Pass options with ARGS="--floor soft --generations 50".
search: install
	$(PY) -m snake_mjx.search $(ARGS)

clean:
	rm -rf $(VENV) .pytest_cache
