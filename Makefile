# losbench: every target sets up .venv first (created if missing, pinned deps installed once).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench venv lock clean

venv: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	@test -x $(PY) || { echo "creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	@$(PY) -c 'import sys; assert sys.version_info[:2] == (3, 11), f"losbench needs Python 3.11, {sys.executable} is {sys.version.split()[0]}"'
	@echo "installing pinned dependencies into $(VENV) (once)"
	@$(PY) -m pip install -q --disable-pip-version-check -r requirements.lock
	@$(PY) -m pip install -q --disable-pip-version-check --no-deps -e .
	@touch $(STAMP)

demo: $(STAMP)
	@$(VENV)/bin/bench selfcheck > /dev/null || $(VENV)/bin/bench selfcheck
	@$(VENV)/bin/bench run bench/plans/default.toml --jobs 2 --out reports/demo

test: $(STAMP)
	@$(VENV)/bin/ruff check .
	@$(VENV)/bin/ruff format --check .
	@$(VENV)/bin/pytest

lint: $(STAMP)
	@$(VENV)/bin/ruff check .
	@$(VENV)/bin/ruff format --check .

bench: $(STAMP)
	@for s in bench/perf/*.py; do case $$s in */__init__.py|*/timing.py) ;; *) echo "== $$s"; $(PY) $$s || exit 1;; esac; done

lock: $(STAMP)
	@{ echo "# Full pinned dependency set for Python 3.11 (direct pins live in pyproject.toml)."; \
	   echo "# Regenerate: make lock"; \
	   $(PY) -m pip freeze --exclude-editable; } > requirements.lock

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .hypothesis
