VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow lint bench docs notebooks clean

$(VENV)/bin/python:
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -q --no-compile -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/gapjax demo --out demo_out

# Three test processes (pytest-xdist; measured faster than two on this 2-core machine), each
# running whole files (tests of one file share compiled programs), the slowest 15 tests
# listed, the wall time printed. Bytecode is written (under .venv/pycache, not beside the
# sources) whatever PYTHONDONTWRITEBYTECODE says: the first process compiles a module, the
# other test processes and their children read it.
test: $(STAMP) lint
	@start=$$(date +%s); \
	env -u PYTHONDONTWRITEBYTECODE PYTHONPYCACHEPREFIX=$(CURDIR)/$(VENV)/pycache \
	$(PY) -m pytest -q -n 3 --dist loadfile --durations=15; status=$$?; \
	echo "make test: pytest took $$(( $$(date +%s) - start )) s of wall time"; exit $$status

# The long checks, with XLA's default optimisation level (XLA_FLAGS set, empty).
test-slow: $(STAMP)
	XLA_FLAGS= $(PY) -m pytest -q -m slow --durations=15

lint: $(STAMP)
	$(VENV)/bin/ruff check gapjax tests sweeps notebooks docs/*.py
	$(VENV)/bin/ruff format --check gapjax tests sweeps notebooks docs/*.py

bench: $(STAMP)
	$(PY) sweeps/bench_gapmap.py
	$(PY) sweeps/bench_global.py
	$(PY) sweeps/bench_default_path.py
	$(PY) sweeps/bench_qp.py
	$(PY) sweeps/bench_local.py
	$(PY) sweeps/bench_episode.py
	$(PY) sweeps/bench_sweep.py
	$(PY) sweeps/bench_cli.py

# The notebook studies at full size (minutes to hours), their figures into notebooks/out/;
# the test suite runs each at its smoke size (tests/test_notebooks.py).
notebooks: $(STAMP)
	for notebook in notebooks/*.py; do $(PY) $$notebook || exit 1; done

# The user's guide and the API reference (mkdocs.yml) into site/, warnings as errors; the test
# suite builds it too (tests/test_docs.py).
docs: $(STAMP)
	$(VENV)/bin/mkdocs build --strict

clean:
	rm -rf $(VENV) demo_out site
