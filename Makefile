# Breather: `make demo` plays the main job, `make test` runs every test, `make check` the fast
# tier: the lint, the pytest tests that need no JACK, sclang, TTS, browser and are not slow (the
# markers in python/pyproject.toml), and the sclang UnitTests that need no server (SC_FAST_TESTS),
# in under a minute.
# All install what they need first (Debian packages when missing, the Python package
# into .venv); a second run is quick and changes nothing.

SHELL := /bin/bash
VENV := .venv
STAMP := $(VENV)/.installed
PYTHON ?= python3
SYSTEM_PACKAGES := supercollider-language supercollider-server supercollider-supernova jackd2 espeak-ng libespeak-ng1 liblo-tools chromium
SYSTEM_COMMANDS := sclang scsynth supernova jackd jack_lsp espeak-ng oscsend chromium

.PHONY: demo test check lint pytest sctest bench setup system clean

# pytest runs from here with the options in python/pyproject.toml (-c), rooted here.
PYTEST := $(VENV)/bin/pytest -c python/pyproject.toml --rootdir .
# What ruff and mypy check, with the settings in python/pyproject.toml; the tests and
# examples need no annotations, but what they annotate is checked.
LINTED := python/src tests/python tests/*.py examples/mirror_client.py examples/blender_import_breath.py \
	sounds/make_breath_sounds.py
MYPY := $(VENV)/bin/mypy --config-file python/pyproject.toml
# The fast tier: what needs none of the markers' tools, and the sclang UnitTest classes that make
# no server (TestBreatherSync needs none either, but waits out its time-outs: about 10 s).
FAST := not realtime and not sclang and not tts and not browser and not slow
SC_FAST_TESTS := TestBreathParams TestBreathPlanner TestBreathSounds TestBreatherFormat TestBreatherFrameClock \
	TestBreatherOSCQuery TestBreatherGlides TestBreatherStateMachine TestBreatherParentWatch

# make demo [TEXT="..."] [TEXT_FILE=path]: speaks through the sound card (JACK or PipeWire's
# JACK), or through JACK's dummy driver when there is none, and records the take into out/.
demo: setup
	tests/harness/with-jack.sh $(VENV)/bin/breather demo --out out \
		$(if $(TEXT),--text "$(TEXT)",$(if $(TEXT_FILE),--text-file "$(TEXT_FILE)",))

# The slowest 25 tests of the run are listed at its end.
test: setup lint
	tests/harness/with-jack.sh $(PYTEST) --durations=25 tests/python
	tests/harness/with-jack.sh tests/harness/run-sclang-tests.sh

# No JACK here: nothing in the fast tier plays in real time.
check: setup lint
	$(PYTEST) -q -m "$(FAST)" tests/python
	set -o pipefail; tests/harness/run-sclang-tests.sh $(SC_FAST_TESTS) | grep -v '^PASS: '

# mypy keeps one cache for the package's check and one for the scripts': they differ in options,
# and a shared cache would be rebuilt by each in turn.
lint: setup
	$(VENV)/bin/ruff check --config python/pyproject.toml $(LINTED)
	$(MYPY) --cache-dir .mypy_cache/package python/src
	$(MYPY) --cache-dir .mypy_cache/scripts --allow-untyped-defs --allow-incomplete-defs \
		$(filter-out python/src,$(LINTED))

pytest: setup
	tests/harness/with-jack.sh $(PYTEST) tests/python

sctest: setup
	tests/harness/with-jack.sh tests/harness/run-sclang-tests.sh

bench: setup
	$(VENV)/bin/python tests/bench_parse.py
	$(VENV)/bin/python tests/bench_sidecar.py
	$(VENV)/bin/python tests/bench_sidecar_load.py
	$(VENV)/bin/python tests/bench_render.py
	$(VENV)/bin/python tests/bench_render_memory.py
	$(VENV)/bin/python tests/bench_batch.py 1000 --dask
	$(VENV)/bin/python tests/bench_realism.py
	$(VENV)/bin/python tests/bench_word_ends.py
	$(VENV)/bin/python tests/bench_visemes.py
	tests/harness/with-jack.sh $(VENV)/bin/python tests/bench_realtime.py
	tests/harness/with-jack.sh $(VENV)/bin/python tests/bench_response.py
	tests/harness/with-jack.sh $(VENV)/bin/python tests/bench_mirror_latency.py
	tests/harness/with-jack.sh $(VENV)/bin/python tests/bench_mirror_sync.py
	tests/harness/with-jack.sh $(VENV)/bin/python tests/bench_crowd.py 8 32 128 --server both

setup: system $(STAMP)

system:
	@missing=""; \
	for c in $(SYSTEM_COMMANDS); do command -v $$c >/dev/null || missing="$$missing $$c"; done; \
	/sbin/ldconfig -p 2>/dev/null | grep -q 'libespeak-ng.so.1 ' || missing="$$missing libespeak-ng"; \
	if [ -n "$$missing" ]; then \
		echo "Installing Debian packages (missing:$$missing)"; \
		sudo=""; [ "$$(id -u)" = 0 ] || sudo=sudo; \
		$$sudo apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -q --no-install-recommends $(SYSTEM_PACKAGES); \
	fi

$(STAMP): python/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e 'python[test,plot]'
	touch $@

clean:
	rm -rf $(VENV) out
