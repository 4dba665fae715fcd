# Two commands for a fresh machine: `make demo` and `make test`; `make compat` installs the wheel the way a
# user would (bpy 4.2, 4.5 and the newest set) and runs the Blender tests on the older Blenders there.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

# The newest bpy of each older supported Blender LTS (`pip index versions bpy`); 5.0 is pyproject's.
BPY_42 := 4.2.23
BPY_45 := 4.5.17

.PHONY: demo test compat setup clean

setup: $(STAMP)

# Compiled at install (no --no-compile): where PYTHONDONTWRITEBYTECODE is set, as on the 2-core machine, every
# process would otherwise compile numpy, matplotlib, dask, ... from source at each import (3.6 CPU s a process).
$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test]'
	touch $(STAMP)

# fig6 at its defaults: region-rendered (exact, no Fresnel prism), 256 samples: <= 0.003 px RMS on both exposures.
demo: $(STAMP)
	$(BIN)/prismlab render fig6 --out renders/fig6 --force
	$(BIN)/prismlab analyze renders/fig6

# The pure tests on both cores (pytest-xdist, whole files per worker: module fixtures are made once; the costliest
# files first, tests/file_costs.txt), then the Blender tests in one process. prismlab's own modules are compiled
# first (the editable install is not). The pure run's asserts are plain: pytest's assertion rewriting re-parses
# every test module in each worker, uncached on a fresh clone (or under PYTHONDONTWRITEBYTECODE), about 3.5 CPU s
# a worker; a failure is run again at once with rewriting (--last-failed) to show its values, and make fails.
test: $(STAMP)
	$(BIN)/python -m compileall -q addon/prismlab >/dev/null
	$(BIN)/python -m pytest -q -n 2 --dist loadfile -m "not blender" --assert=plain || \
	  { $(BIN)/python -m pytest -q --last-failed --last-failed-no-failures none -m "not blender"; exit 1; }
	$(BIN)/python -m pytest -q -m blender

# The wheel as a user installs it (scripts/compat_wheel.py): built from the checkout once, then in fresh
# venvs in a temporary folder outside the checkout, with no constraints file (pip's cache is used):
# `pip install <wheel> bpy==$(BPY_42)` (the lowest Blender; pip takes the newest numpy it allows, 2.x) and
# `pip install <wheel> bpy==$(BPY_45)`, each then running the Blender tests against the installed wheel,
# and `pip install <wheel>` (the newest of everything pyproject's ranges allow: bpy 5.0); in each, from a
# folder outside the checkout, fig6 rendered and analyzed at its defaults (<= 0.003 px RMS, --strict).
# With a Blender binary on the PATH (Debian 12's is 3.4.1) also the binary's own checks
# (tests/blender/test_blender_binary.py: the refusal below 4.2, exit statuses).
compat: $(STAMP)
	$(BIN)/python scripts/compat_wheel.py --tests "bpy==$(BPY_42)" --tests "bpy==$(BPY_45)" ""
	if command -v blender >/dev/null; then $(BIN)/python -m pytest -q -p no:cacheprovider tests/blender/test_blender_binary.py; \
	else echo "compat: no blender binary on the PATH; its checks skipped"; fi

clean:
	rm -rf $(VENV) .venv-bpy* build dist addon/*.egg-info
