# drumgen: one-command set-up on a fresh Debian machine (Python 3.11, root).
#   make demo   - venv + install + Debian's liggghts, then the main job on the `small` preset
#   make test   - the same set-up, then the default test suite
#   make test-slow - the slow tests too
VENV ?= .venv
PY := $(VENV)/bin/python
PYTHON ?= python3
PYTEST_WORKERS ?= 2

.PHONY: setup liggghts demo test test-slow lint wheel-test clean

$(VENV)/.installed: pyproject.toml setup.py constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -c constraints.txt -e ".[test]"
	touch $@

setup: $(VENV)/.installed liggghts

# Debian's LIGGGHTS 3.8.0 (not a pip package). Needs root for apt-get.
liggghts:
	@command -v liggghts >/dev/null 2>&1 || { \
	  echo "installing Debian's liggghts (apt-get)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends liggghts >/dev/null; }

demo: setup
	$(VENV)/bin/drumgen demo --out demo_out

test: setup
	$(VENV)/bin/pytest -q -n $(PYTEST_WORKERS) --durations=15

test-slow: setup
	$(VENV)/bin/pytest -q -n $(PYTEST_WORKERS) -m "slow or not slow" --durations=25

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) build dist *.egg-info demo_out
