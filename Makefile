# Two commands for a fresh machine: `make demo` and `make test`; `make compat` installs the wheel the way a
# user would (the lowest and the newest supported sets) and runs the Blender tests on the older Blenders.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

# The newest bpy of each older supported Blender LTS (`pip index versions bpy`); 5.0 is pyproject's.
BPY_42 := 4.2.23
BPY_45 := 4.5.17

.PHONY: demo test compat setup clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -c constraints.txt -e '.[test]'
	touch $(STAMP)

# fig6 at its defaults: region-rendered (exact, no Fresnel prism), 256 samples: <= 0.003 px RMS on both exposures.
demo: $(STAMP)
	$(BIN)/prismlab render fig6 --out renders/fig6 --force
	$(BIN)/prismlab analyze renders/fig6

test: $(STAMP)
	$(BIN)/python -m pytest -q

# The Blender tests on the older Blenders: .venv's exact pins (constraints.txt) but bpy==$(BPY_<nn>).
.venv-bpy%/.installed: pyproject.toml constraints.txt
	test -x .venv-bpy$*/bin/python || $(PYTHON) -m venv .venv-bpy$*
	grep -v '^bpy==' constraints.txt > .venv-bpy$*/constraints.txt
	.venv-bpy$*/bin/python -m pip install --quiet --disable-pip-version-check --no-compile -c .venv-bpy$*/constraints.txt -e '.[test]' bpy==$(BPY_$*)
	touch $@

# 1. The wheel as a user installs it (scripts/compat_wheel.py): built from the checkout, installed in fresh
#    venvs in a temporary folder outside it with no constraints -- `pip install <wheel> bpy==$(BPY_42)`
#    (the lowest Blender; pip takes the newest numpy it allows, 2.x) and `pip install <wheel>` (the newest
#    of everything pyproject's ranges allow) -- then fig6 rendered and analyzed at its defaults there.
# 2. The Blender tests on bpy 4.2 and 4.5; with a Blender binary on the PATH (Debian 12's is 3.4.1) also
#    the binary's own checks (tests/blender/test_blender_binary.py: the refusal below 4.2, exit statuses).
compat: $(STAMP) .venv-bpy42/.installed .venv-bpy45/.installed
	$(BIN)/python scripts/compat_wheel.py "bpy==$(BPY_42)" ""
	.venv-bpy42/bin/python -m pytest -q -p no:cacheprovider -m blender --ignore=tests/blender/test_blender_binary.py
	.venv-bpy45/bin/python -m pytest -q -p no:cacheprovider -m blender --ignore=tests/blender/test_blender_binary.py
	if command -v blender >/dev/null; then $(BIN)/python -m pytest -q -p no:cacheprovider tests/blender/test_blender_binary.py; \
	else echo "compat: no blender binary on the PATH; its checks skipped"; fi

clean:
	rm -rf $(VENV) .venv-bpy* build dist addon/*.egg-info
