# Two commands for a fresh machine: `make demo` and `make test`; `make compat` runs the Blender tests
# on the older supported Blenders too (bpy wheels pinned exactly, one venv each).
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

# fig6 region-rendered (the default: exact, no Fresnel prism) at 256 samples: <= 0.003 px RMS on both exposures.
demo: $(STAMP)
	$(BIN)/prismlab render fig6 --out renders/fig6 --force --samples 256
	$(BIN)/prismlab analyze renders/fig6

# The pure tests on both cores (pytest-xdist, whole files per worker: module fixtures are made once), then the
# Blender tests in one process. prismlab's own modules are compiled first (the editable install is not).
test: $(STAMP)
	$(BIN)/python -m compileall -q addon/prismlab >/dev/null
	$(BIN)/python -m pytest -q -n 2 --dist loadfile -m "not blender"
	$(BIN)/python -m pytest -q -m blender

# The project's dependencies with bpy==$(BPY_<nn>), constraints.txt less its bpy pin, then the project.
.venv-bpy%/.installed: pyproject.toml constraints.txt scripts/compat_requirements.py
	test -x .venv-bpy$*/bin/python || $(PYTHON) -m venv .venv-bpy$*
	grep -v '^bpy==' constraints.txt > .venv-bpy$*/constraints.txt
	$(PYTHON) scripts/compat_requirements.py $(BPY_$*) > .venv-bpy$*/requirements.txt
	.venv-bpy$*/bin/python -m pip install --quiet --disable-pip-version-check --no-compile -c .venv-bpy$*/constraints.txt -r .venv-bpy$*/requirements.txt
	.venv-bpy$*/bin/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
	touch $@

# The Blender tests on bpy 4.2 and 4.5; with a Blender binary on the PATH (Debian 12's is 3.4.1) also
# the binary's own checks (tests/blender/test_blender_binary.py: the refusal below 4.2, exit statuses).
compat: $(STAMP) .venv-bpy42/.installed .venv-bpy45/.installed
	.venv-bpy42/bin/python -m pytest -q -p no:cacheprovider -m blender --ignore=tests/blender/test_blender_binary.py
	.venv-bpy45/bin/python -m pytest -q -p no:cacheprovider -m blender --ignore=tests/blender/test_blender_binary.py
	if command -v blender >/dev/null; then $(BIN)/python -m pytest -q -p no:cacheprovider tests/blender/test_blender_binary.py; \
	else echo "compat: no blender binary on the PATH; its checks skipped"; fi

clean:
	rm -rf $(VENV) .venv-bpy* build dist addon/*.egg-info
