# Two entry points, each builds the virtual environment from nothing when needed:
#   make demo   - the demo mission (see README)
#   make test   - the test suite
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

CHROMIUM := /usr/bin/chromium

.PHONY: demo test lint bench headless clean setup chromium

setup: $(STAMP) chromium

# The live view's browser test drives Debian's chromium (Playwright's Python package
# launches it; it never downloads a browser of its own). Installed only when missing.
chromium:
	@test -x $(CHROMIUM) || { echo "installing Debian's chromium for the browser test"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium \
		>/dev/null; } || { echo "make: could not install chromium (needs root and apt):" \
		"apt-get install chromium" >&2; exit 1; }

$(STAMP): pyproject.toml swarm_common/dialect/acoapf.xml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "Python 3.11+ is needed (found %s); set PYTHON=..." % sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	$(PY) -m swarm_common.dialect
	@touch $(STAMP)

# The paper's mission flown over MAVLink: vehicle-sim in its own process on loopback UDP,
# the planner against it. Scaled 1:10 (100 m cells, R = 300 m: the same mission in cell
# units) with the vehicles' clock at 40x, so it takes about a minute and a half here.
demo: $(STAMP)
	$(VENV)/bin/gcs-planner demo missions/paper.yaml --scale 0.1 --speedup 40 --seed 1 \
		--out demo-out

test: $(STAMP) chromium
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# The paper's simulation without MAVLink: one run with figures, and the Monte-Carlo table.
headless: $(STAMP)
	$(VENV)/bin/gcs-planner simulate missions/paper.yaml --case 2 --seed 1 \
		--json out/paper-summary.json --plot out/paper.png

bench: $(STAMP)
	$(VENV)/bin/gcs-planner bench missions/paper.yaml --seeds 20 --json out/bench.json \
		--plot out/bench-coverage.png
	$(PY) benchmarks/bench_decide.py

clean:
	rm -rf $(VENV) out demo-out
