# Two commands on a fresh machine: `make demo` (the main job) and `make test`.
# The first use creates an isolated environment in .venv and installs botlab into it.
PYTHON ?= python3
VENV ?= .venv
BIN = $(VENV)/bin

CHROMIUM ?= /usr/bin/chromium

.PHONY: demo test install lcmtypes clean chromium

demo: $(VENV)/.installed
	$(BIN)/botlab demo

test: $(VENV)/.installed chromium
	$(BIN)/python -m pytest -q

# The GUI's browser tests drive Debian's Chromium (Playwright never downloads a browser here).
# Installed when absent and we are root; otherwise say how, and those tests skip with that reason.
chromium:
	@if [ -x $(CHROMIUM) ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "installing chromium for the GUI's browser tests"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	else \
		echo "note: $(CHROMIUM) is absent and this is not root: the GUI's browser tests will skip" \
		     "(install it with: sudo apt-get install chromium)"; \
	fi

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,ray]'
	touch $@

# Regenerate botlab/msgs/<package>/ from lcmtypes/*.lcm with the lcm wheel's lcm-gen, and (with a JDK)
# the Java types for lcm-spy in build/botlab_lcmtypes.jar (`botlab spy` builds its own when missing).
lcmtypes: $(VENV)/.installed
	$(BIN)/python -m botlab.msgs.generate
	if command -v javac >/dev/null; then $(BIN)/python -m botlab.msgs.java --out build/botlab_lcmtypes.jar; \
	else echo "no JDK: Java types for lcm-spy not built"; fi

clean:
	rm -rf $(VENV) build *.egg-info
