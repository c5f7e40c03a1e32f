# Two entry points, each builds the virtual environment from nothing when needed:
#   make demo   - the demo mission (see README)
#   make test   - the test suite
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test lint bench clean setup

setup: $(STAMP)

$(STAMP): pyproject.toml swarm_common/dialect/acoapf.xml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "Python 3.11+ is needed (found %s); set PYTHON=..." % sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	$(PY) -m swarm_common.dialect
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/gcs-planner simulate missions/paper.yaml --case 2 --seed 1 \
		--json out/paper-summary.json --plot out/paper.png

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(VENV)/bin/gcs-planner bench missions/paper.yaml --seeds 20 --json out/bench.json

clean:
	rm -rf $(VENV) out
