VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow lint bench clean

$(VENV)/bin/python:
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/gapjax demo --out demo_out

test: $(STAMP) lint
	$(PY) -m pytest -q

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

lint: $(STAMP)
	$(VENV)/bin/ruff check gapjax tests sweeps notebooks
	$(VENV)/bin/ruff format --check gapjax tests sweeps notebooks

bench: $(STAMP)
	$(PY) sweeps/bench_gapmap.py
	$(PY) sweeps/bench_global.py
	$(PY) sweeps/bench_qp.py

clean:
	rm -rf $(VENV) demo_out
