# Two commands for a newcomer: `make demo` and `make test` (both set up .venv first).
VENV ?= .venv
PY := $(VENV)/bin/python
# torch is installed first and separately so GPU users can pick their CUDA build:
#   make TORCH="torch --index-url https://download.pytorch.org/whl/cu124" test
TORCH ?= torch==2.13.0
DEMO_OUT ?= demo_out

.PHONY: install demo lint test bench clean ui mutation

# `make demo` installs the runtime only (torch and the core dependencies of pyproject.toml):
# no diffusion stack, no test, browser-test or Ray extras. It byte-compiles the package too:
# an editable install does not, and without the .pyc files every command compiles the
# package's 250 modules again (0.1–0.2 s; always where PYTHONDONTWRITEBYTECODE is set).
$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q $(TORCH)
	$(PY) -m pip install -q -e .
	$(PY) -m compileall -q src >/dev/null
	touch $@

# `make test` (and lint) add everything CI installs: the test tools and the diffusion stack
# (dev), the UI and its browser tests (ui-test), and Ray, so that the tests of
# `flexiclip batch --executor ray` run here as they do in CI instead of skipping.
$(VENV)/.installed-test: $(VENV)/.installed pyproject.toml
	$(PY) -m pip install -q -e ".[dev,ui-test,ray]"
	touch $@

# `make ui` adds the UI extra (gradio) to the runtime.
$(VENV)/.installed-ui: $(VENV)/.installed pyproject.toml
	$(PY) -m pip install -q -e ".[ui]"
	touch $@

install: $(VENV)/.installed

# Test-only JavaScript tools (the Lottie spec's JSON schema, lottie-web), pinned in
# .ci/node/package-lock.json and installed inside the project; without npm those tests skip
# (with CI=true, as in CI, a missing npm fails here and any skip but CUDA's fails the tests).
NODE_TOOLS := .ci/node/node_modules/.installed
$(NODE_TOOLS): .ci/node/package-lock.json
	@if command -v npm >/dev/null 2>&1; then npm ci --prefix .ci/node --no-audit --no-fund --loglevel=error && touch $@; \
	elif [ "$${CI:-}" = true ]; then echo "make: error: npm not found (CI=true): install nodejs and npm" >&2; exit 1; \
	else echo "make: npm not found; the Lottie schema and lottie-web tests will skip"; fi

demo: $(VENV)/.installed
	$(VENV)/bin/flexiclip demo --out $(DEMO_OUT)

ui: $(VENV)/.installed-ui
	$(VENV)/bin/flexiclip ui --workdir flexiclip_ui

# Lint (ruff) and types (mypy, settings in pyproject.toml); `make test` runs both first.
lint: $(VENV)/.installed-test
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/mypy

# What CI runs (.ci/run calls it with CI=true: then only CUDA tests may skip; -rs lists the skips).
test: $(VENV)/.installed-test $(NODE_TOOLS) lint
	$(PY) -m pytest -q -rs

# Mutation testing of the core modules (mutmut, the `mutation` extra): slow on 2 cores, so it runs
# by hand like a benchmark, not in CI. MUTATE=path/to/module.py narrows it; results in benchmarks/README.md.
MUTATE ?=
mutation: $(VENV)/.installed-test
	$(PY) -m pip install -q -e ".[mutation]"
	$(PY) -m benchmarks.mutation $(MUTATE)

# The quick speed set: the deformer, the posing chain and the renderer (each prints JSON,
# under a minute on 2 cores, bundled data only). The slower ones (a whole step, the
# command against an old commit, batch, real size) and the quality benchmarks and studies
# run by hand: python -m benchmarks.speed.step --help, see benchmarks/README.md.
bench: $(VENV)/.installed
	$(PY) -m benchmarks.speed.deform
	$(PY) -m benchmarks.speed.motion
	$(PY) -m benchmarks.speed.render

clean:
	rm -rf $(VENV) $(DEMO_OUT) flexiclip_ui .pytest_cache .mypy_cache .ruff_cache .ci/node/node_modules mutants
