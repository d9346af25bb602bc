# bumptool — two commands do everything: `make view` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
BUMPTOOL := $(VENV)/bin/bumptool
PYTEST_ARGS ?=
# make test runs the suite in this many pytest-xdist workers: one more than the cores, since many
# tests wait on a subprocess (PYTEST_JOBS=0 runs it in one process).
PYTEST_JOBS ?= $(shell echo $$(( $$(nproc) + 1 )))

.PHONY: setup system-packages view test lint bench clean textures peers

setup: system-packages $(VENV)/.installed node_modules/.installed textures

# Debian packages the viewer and the tests need: Mesa (EGL + llvmpipe) and Xvfb for window tests;
# node and npm (the glTF-Validator and MikkTSpace reference) and Python's venv when missing.
SYSTEM_PACKAGES := xvfb xauth libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 libglx-mesa0
system-packages:
	@missing=""; for p in $(SYSTEM_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	command -v npm >/dev/null 2>&1 || missing="$$missing nodejs npm"; \
	$(PYTHON) -c "import venv, ensurepip" 2>/dev/null || missing="$$missing python3-venv"; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

# pip is upgraded once, when the venv is made (dependency groups need pip >= 25.1), not on every
# change of pyproject.toml.
$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip

# The editable install uses setuptools' meta-path finder (so no top-level plugins/, shaders/ or
# assets/ module becomes importable); setuptools prints an informational banner about that finder
# on every install, which is all it would print: filter that one message.
# The example third-party plugin (examples/bumptool-relief) is installed beside it, as its users
# would install it: it shows in `bumptool plugins`, the viewer and `--technique all`.
$(VENV)/.installed: pyproject.toml examples/bumptool-relief/pyproject.toml | $(PY)
	@$(PY) -c "import pip, sys; sys.exit(tuple(map(int, pip.__version__.split('.')[:2])) < (25, 1))" || $(PIP) install -q --upgrade pip
	PYTHONWARNINGS="ignore:Editable installation" $(PIP) install -q -e . --group dev
	PYTHONWARNINGS="ignore:Editable installation" $(PIP) install -q --no-deps --no-build-isolation -e examples/bumptool-relief
	touch $@

node_modules/.installed: package.json package-lock.json
	npm ci --silent --no-audit --no-fund
	touch $@

# Procedural, deterministic texture sets (diffuse, height, normal) for the default scene.
textures: $(VENV)/.installed
	@$(PY) -m bumptool.preprocess.textures --quiet

view: setup
	$(BUMPTOOL) view

# The tests include bench --vs-pyrender, so they need the pyrender peer venv too (about 20 s once).
# The tests start bumptool in hundreds of subprocesses, most of them forked from a fork server that
# has imported bumptool already (tests/cli_contract.py; BUMPTOOL_TEST_EXEC=1 starts each afresh).
# Bytecode: bumptool's is compiled once here (an editable install compiles none), and the run may
# write bytecode caches (__pycache__, git-ignored) even where PYTHONDONTWRITEBYTECODE is set: without
# them each xdist worker rewrites every test module's asserts again (5 s a process instead of 2 s)
# and each fresh interpreter compiles bumptool again; compileall only rewrites what changed.
test: setup peers
	@$(PY) -m compileall -q bumptool plugins assets shaders examples/bumptool-relief/src >/dev/null
	PYTHONDONTWRITEBYTECODE= $(PY) -m pytest -n $(PYTEST_JOBS) --dist worksteal $(PYTEST_ARGS)

# ruff (configured in pyproject.toml) over the tree, and mypy over the public plugin API.
lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy bumptool/__init__.py bumptool/render/hookspecs.py bumptool/render/technique.py bumptool/render/contract.py bumptool/testing.py

bench: setup
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

# Peers for `bumptool bench --vs-pyrender`, each in its own venv: pyrender pins PyOpenGL 3.1.0,
# which must not replace the main venv's PyOpenGL. About 25 s on first run, then nothing.
PYRENDER_PEER := .peers/pyrender
peers: $(PYRENDER_PEER)/.installed

$(PYRENDER_PEER)/.installed:
	$(PYTHON) -m venv $(PYRENDER_PEER)
	$(PYRENDER_PEER)/bin/pip install -q pyrender==0.1.45
	touch $@

clean:
	rm -rf $(VENV) node_modules build dist *.egg-info assets/textures .peers
