# `make demo` and `make test` each do all set-up from a fresh clone.
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/toolbox demo

test: $(STAMP)
	MPLBACKEND=Agg MUJOCO_GL=disable TOOLBOX_FAST=1 $(PY) -m pytest -q -n 2 tests \
		--doctest-modules toolbox/mor toolbox/sim toolbox/mazes toolbox/planning toolbox/nets toolbox/vgl toolbox/xp.py models mjcf/__init__.py

lint: $(STAMP)
	$(VENV)/bin/ruff check toolbox models tests benchmarks

bench: $(STAMP)
	MPLBACKEND=Agg $(PY) benchmarks/mor_speed.py

clean:
	rm -rf $(VENV) build *.egg-info
