# Chekhov: every target creates .venv/ and installs the project (with its test and dev
# extras) when the venv is missing or older than pyproject.toml.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PLANS := $(wildcard plans/*.yaml)
BUILD := build

.PHONY: test demo lint bench schemas check-artifacts gl clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@# Offscreen rendering (pictures of the biped) needs EGL or OSMesa; the script installs
	@# the Debian packages when neither works. Without them only the rendering is skipped.
	@sh tools/install-gl.sh $(BIN)/python || echo "warning: no OpenGL backend; rendering tests will be skipped"
	@touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

demo: $(STAMP)
	@mkdir -p $(BUILD)
	$(BIN)/python -m chekhov_compile.demo $(BUILD)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python -m benchmarks

schemas: $(STAMP)
	$(BIN)/python -m chekhov_compile.plan.schema schemas/qsp.schema.json

check-artifacts: $(STAMP)
	@mkdir -p $(BUILD)
	@set -e; for plan in $(PLANS); do \
	  out=$(BUILD)/$$(basename $$plan .yaml).qcp.h5; \
	  $(BIN)/qsp-compile $$plan -o $$out; \
	  $(BIN)/qsp-compile check $$out; \
	done

gl: $(STAMP)
	sh tools/install-gl.sh $(BIN)/python

clean:
	rm -rf $(BUILD) .pytest_cache .mypy_cache .ruff_cache
