# make run  : create/refresh .venv, install, start the emulator on its embedded default config
# make test : create/refresh .venv, install, run the whole pytest suite: tests/ and examples/
#             (pyproject testpaths; tests/testkit runs every examples/*.py script against a vehicle)
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test test-slow bench venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	# MAVProxy lean: its full dependency set pulls ~1 GB of GUI libraries
	$(PY) -m pip install --quiet --no-deps 'MAVProxy==1.8.75'
	$(VENV)/bin/slung-sitl warmup
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/slung-sitl run --state-dir state $(ARGS)

test: $(STAMP)
	$(PY) -m pytest $(PYTEST_ARGS)

test-slow: $(STAMP)
	$(PY) -m pytest -m slow $(PYTEST_ARGS)

bench: $(STAMP)
	$(VENV)/bin/slung-sitl bench $(ARGS)

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
