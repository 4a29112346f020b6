# Two commands for a newcomer: `make demo` and `make test` (both set up .venv first).
VENV ?= .venv
PY := $(VENV)/bin/python
# torch is installed first and separately so GPU users can pick their CUDA build:
#   make TORCH="torch --index-url https://download.pytorch.org/whl/cu124" test
TORCH ?= torch==2.13.0
DEMO_OUT ?= demo_out

.PHONY: install demo test bench clean ui

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q $(TORCH)
	$(PY) -m pip install -q -e ".[dev,ui-test]"
	touch $@

install: $(VENV)/.installed

demo: $(VENV)/.installed
	$(VENV)/bin/flexiclip demo --out $(DEMO_OUT)

ui: $(VENV)/.installed
	$(VENV)/bin/flexiclip ui --workdir flexiclip_ui

test: $(VENV)/.installed
	$(PY) -m pytest -q

bench: $(VENV)/.installed
	$(PY) benchmarks/deform.py
	$(PY) benchmarks/render.py

clean:
	rm -rf $(VENV) $(DEMO_OUT) flexiclip_ui .pytest_cache
