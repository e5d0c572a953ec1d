# Everything runs from a local virtual environment that `make` creates on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python

.PHONY: install render-deps test bench search figures clean

$(VENV)/.installed: pyproject.toml requirements-lock.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements-lock.txt
	$(PY) -m pip install -q --no-deps -e .
	touch $@

# GPU=cuda12 adds JAX's CUDA plugin (requirements-cuda12.txt) on top of the CPU lock.
GPU ?=
ifneq ($(GPU),)
INSTALLED_GPU := $(VENV)/.installed-$(GPU)
endif

$(VENV)/.installed-%: requirements-%.txt $(VENV)/.installed
	$(PY) -m pip install -q -r $<
	touch $@

install: $(VENV)/.installed $(INSTALLED_GPU) render-deps

# MuJoCo's offscreen renderer needs OpenGL without a display: EGL (GPU drivers) or OSMesa. On
# Debian/Ubuntu without either, install OSMesa (as root; prints what to do otherwise).
render-deps:
	@ldconfig -p | grep -q -e libOSMesa -e libEGL_nvidia || \
	  { command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ] && \
	    (apt-get update -qq && apt-get install -y -qq libosmesa6 >/dev/null) ; } || \
	  echo "warning: no OSMesa/EGL found; rendering needs 'apt-get install libosmesa6'"

# Two workers (the CI machine has 2 cores); a test file stays on one worker so that its
# compiled-once fixtures are compiled once, and files go out longest first (tests/conftest.py).
# pytest's exit code 5 (no tests) fails the target.
test: install
	$(PY) -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder --durations=12 tests

bench: install
	$(PY) -m snake_mjx.bench --out bench.json

# A real default search (hard floor, 32 individuals, 12 generations, T = 4 s): minutes on a CPU,
# seconds per generation on a GPU. Pass options with ARGS="--floor soft --generations 50".
search: install
	$(PY) -m snake_mjx.search $(ARGS)

# Every generated table and figure of the docs (results, performance, configuration) from the
# committed results, no GPU needed.
figures: install
	$(PY) experiments/figures.py
	$(PY) experiments/performance_tables.py
	$(PY) experiments/config_reference.py

clean:
	rm -rf $(VENV) .pytest_cache
