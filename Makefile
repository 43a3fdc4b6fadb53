# TreeGen developer commands. Everything sets itself up from nothing on first use.

# The Blender lines of the test matrix, oldest first: the oldest supported LTS, the newest
# LTS, 5.0 (the last line on Python 3.11 and numpy 1.26) and the newest release. Each is a
# venv made by its own Python from its pinned requirements file; the wheels of bpy 4.2 to
# 5.0 are built for Python 3.11, those of 5.1 and later for Python 3.13.
VENV42 ?= .venv42
REQ42 ?= requirements/bpy-4.2.txt
VENV45 ?= .venv45
REQ45 ?= requirements/bpy-4.5.txt
VENV50 ?= .venv
REQ50 ?= requirements/bpy-5.0.txt
VENV53 ?= .venv53
REQ53 ?= requirements/bpy-5.3.txt
LINE_VENVS = $(VENV42) $(VENV45) $(VENV50) $(VENV53)

# A Python X.Y that runs and can make venvs: the one on the PATH, else pyenv's (whose
# `pythonX.Y` shim fails unless pyenv selects that version, as on a CI machine whose global
# Python is another), else the system's. `make PYTHON311=/path/to/python3.11` (or
# PYTHON313) overrides it. Looked for only when a venv is made.
find_python = $(shell for p in python$(1) "$${PYENV_ROOT:-$$HOME/.pyenv}"/versions/$(1)*/bin/python$(1) \
  /usr/local/bin/python$(1) /usr/bin/python$(1); do \
  "$$p" -c 'import sys, venv, ensurepip; sys.exit(sys.version_info[:2] != tuple(map(int, "$(1)".split("."))))' \
  >/dev/null 2>&1 && { command -v "$$p"; exit 0; }; done; echo python$(1))
PYTHON311 ?= $(call find_python,3.11)
PYTHON313 ?= $(call find_python,3.13)

# The venv of the single-venv targets (demo, build, bench, docs, ...): the 5.0 line unless
# VENV names another (`make demo VENV=.venv53`); a VENV that is none of the lines is made
# by PYTHON from REQ.
VENV ?= $(VENV50)
REQ ?= $(REQ50)
PYTHON ?= $(PYTHON311)
PY = $(VENV)/bin/python
PYTEST_ARGS ?= -q

.PHONY: chromium test test-one demo view bench bench-huge build wheel docs docs-images clean venv

# A venv is (re)made when its requirements file changes.
define line_venv
$(1)/.installed: $(2)
	@test -x "$$$$(command -v $(3))" || { echo "make: $(3) is missing: $(1) needs it (set $(4)=/path/to/it)" >&2; exit 1; }
	rm -rf $(1)
	$(3) -m venv $(1)
	$(1)/bin/pip install --quiet --disable-pip-version-check -r $(2)
	touch $$@
endef
$(eval $(call line_venv,$(VENV42),$(REQ42),$$(PYTHON311),PYTHON311))
$(eval $(call line_venv,$(VENV45),$(REQ45),$$(PYTHON311),PYTHON311))
$(eval $(call line_venv,$(VENV50),$(REQ50),$$(PYTHON311),PYTHON311))
$(eval $(call line_venv,$(VENV53),$(REQ53),$$(PYTHON313),PYTHON313))
ifeq ($(filter $(VENV),$(LINE_VENVS)),)
$(eval $(call line_venv,$(VENV),$(REQ),$$(PYTHON),PYTHON))
endif

venv: $(VENV)/.installed

# The Khronos glTF Validator (npm, pinned by package-lock.json) that the CLI tests and the
# demo run on every glTF file they write, and three.js for `treegen view` and its test.
# A node_modules that is a link (a git worktree sharing its main checkout's) is left alone:
# `npm ci` would empty the folder it points at, under every checkout that uses it.
node_modules/.installed: package.json package-lock.json
	@if [ -L node_modules ]; then echo "make: node_modules links to $$(readlink node_modules); not reinstalling it there"; \
	  else echo npm ci --no-audit --no-fund; npm ci --no-audit --no-fund; fi
	touch $@

# Debian's chromium, which tests/cli/test_viewer.py drives headless: installed when missing
# and we are root (CI is); otherwise the viewer test fails saying what to install.
chromium:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 \
	  && apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } \
	  || echo "make: chromium is missing (apt-get install -y chromium as root)" >&2

# The whole suite under every Blender line, newest first; the cross-line tests of each run
# (tests/helpers/lines.py) compare every line's trees, so all venvs are made first.
test: $(foreach v,$(LINE_VENVS),$(v)/.installed) node_modules/.installed chromium
	$(MAKE) --no-print-directory test-one VENV=$(VENV53)
	$(MAKE) --no-print-directory test-one VENV=$(VENV50)
	$(MAKE) --no-print-directory test-one VENV=$(VENV45)
	$(MAKE) --no-print-directory test-one VENV=$(VENV42)

test-one: node_modules/.installed
	TREEGEN_LINE_VENVS="$(LINE_VENVS)" $(VENV)/bin/python -m pytest $(PYTEST_ARGS) tests

# The oak (seed 1) in out/demo/; DEMO_ARGS="--preset lab_tree" grows the chapter's own tree.
DEMO_ARGS ?=
demo: $(VENV)/.installed node_modules/.installed
	$(PY) -m treegen_addon.cli.demo $(DEMO_ARGS)

# The demo tree in the browser: `treegen view` serves the three.js page (three from
# node_modules) on 127.0.0.1 and prints the URL; Ctrl-C stops it. VIEW_ARGS=--no-browser
# only prints the URL; VIEW_FILE=other.glb shows another file.
VIEW_FILE ?= out/demo/tree.glb
VIEW_ARGS ?=
view: $(VENV)/.installed node_modules/.installed
	@test -f $(VIEW_FILE) || [ "$(VIEW_FILE)" != out/demo/tree.glb ] || $(MAKE) --no-print-directory demo
	$(PY) -m treegen_addon view $(VIEW_FILE) $(VIEW_ARGS)

# Timings of growth, build, animation and export against Blender's own floor: a table, and
# out/bench.json. bench: W-default (seeds 1-20) and W-large (seeds 1-5); bench-huge: W-huge.
BENCH_ARGS ?=
bench: $(VENV)/.installed
	$(PY) bench/bench.py $(BENCH_ARGS)

bench-huge: $(VENV)/.installed
	$(PY) bench/bench.py --huge $(BENCH_ARGS)

# The installable extension zip (dist/treegen-<version>.zip), validated and built by
# Blender's own extension builder from the venv's bpy; fails on any manifest or build error.
build: $(VENV)/.installed
	$(PY) tools/build_extension.py --source-dir . --output-dir dist

# The `treegen` command as a pip package (dist/treegen-<version>-py3-none-any.whl, from
# pyproject.toml): `pip install dist/treegen-*.whl` into any Python with bpy. pip fetches the
# build backend (setuptools) from PyPI into an isolated build environment.
wheel: $(VENV)/.installed
	rm -rf build treegen.egg-info
	$(PY) -m pip wheel --quiet --disable-pip-version-check --no-deps --wheel-dir dist .
	rm -rf build treegen.egg-info

# docs/parameters.md (from the parameter dataclass) and the gallery of docs/index.md (from the
# presets) are generated; tests check both are current.
docs: $(VENV)/.installed
	$(PY) tools/gen_param_docs.py

# The manual's pictures (docs/images/*.png): every built-in preset, a wind strip and the rig,
# rendered with Cycles on the CPU from the venv's bpy. About 15 minutes on two cores: a
# preset's two views take 30 s (palm, broadleaf) to 1.5 min (weeping willow), the strip and
# the rig about 15 s each. `.venv/bin/python tools/render_docs_images.py --only preset_oak,rig`
# renders just those.
docs-images: $(VENV)/.installed
	$(PY) tools/render_docs_images.py --out docs/images

clean:
	rm -rf out dist .pytest_cache
