# Two commands on a fresh machine: `make demo` (the main job) and `make test`.
# The first use creates an isolated environment in .venv and installs botlab into it.
PYTHON ?= python3
VENV ?= .venv
BIN = $(VENV)/bin

.PHONY: demo test install lcmtypes clean

demo: $(VENV)/.installed
	$(BIN)/botlab demo

test: $(VENV)/.installed
	$(BIN)/python -m pytest -q

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

# Regenerate botlab/msgs/<package>/ from lcmtypes/*.lcm with the lcm wheel's lcm-gen, and (with a JDK)
# the Java types for lcm-spy in build/botlab_lcmtypes.jar (`botlab spy` builds its own when missing).
lcmtypes: $(VENV)/.installed
	$(BIN)/python -m botlab.msgs.generate
	if command -v javac >/dev/null; then $(BIN)/python -m botlab.msgs.java --out build/botlab_lcmtypes.jar; \
	else echo "no JDK: Java types for lcm-spy not built"; fi

clean:
	rm -rf $(VENV) build *.egg-info
