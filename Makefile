# make eval: install into .venv (if needed) and run the whole workflow on the default config.
# make test: same install, then ruff and the whole test suite.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
JOBS ?= 2

.PHONY: install test test-blender test-slurm eval lint bench clean release-model bundle-model blender-addon

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "reslgan needs Python >= 3.11 (found " + sys.version.split()[0] + "); set PYTHON=python3.11")'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[train,test,bench,slurm]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -ra

# make test-blender: Blender's own BVH importer against our FK, and `reslgan stylize` in Blender's Python
# (tests/test_blender.py, marker `blender`). The `blender` extra's bpy (Python 3.11 only, ~1 GB with its numpy<2
# pin) goes into its own venv so the project's NumPy is left alone; reslgan goes in with --no-deps and only its
# base dependencies (numpy, which bpy's 1.x satisfies, and PyYAML): no torch, no scipy, as in Blender. The
# X11/GL libraries bpy links are apt-installed only if ldd misses one.
BLENDER_PYTHON ?= $(BIN)/python
BLENDER_VENV ?= $(VENV)/blender
BPY_APT := libx11-6 libxext6 libxrender1 libxfixes3 libxi6 libxkbcommon0 libsm6 libice6 libgl1

test-blender: $(STAMP)
	@$(BLENDER_PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else "bpy needs Python 3.11 (found " + sys.version.split()[0] + "); set BLENDER_PYTHON=python3.11")'
	test -x $(BLENDER_VENV)/bin/python || $(BLENDER_PYTHON) -m venv $(BLENDER_VENV)
	$(BLENDER_VENV)/bin/python -m pip install -q "$$($(BIN)/python -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["blender"])')"
	$(BLENDER_VENV)/bin/python -m pip install -q $$($(BIN)/python -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"])')
	$(BLENDER_VENV)/bin/python -m pip install -q --no-deps -e .
	! ldd $(BLENDER_VENV)/lib/python3.11/site-packages/bpy/__init__.so | grep 'not found' || \
		{ apt-get update -q && apt-get install -y -q --no-install-recommends $(BPY_APT); }
	RESLGAN_BPY_PYTHON=$(abspath $(BLENDER_VENV))/bin/python $(BIN)/python -m pytest -q -ra -m blender tests/test_blender.py

# make test-slurm (root and apt; not part of `make test`): the CI workflow through workflow/profiles/slurm on the
# SLURM that answers, else on a single-node one it installs, starts and stops; every job must go through sbatch,
# metrics equal a local run's, a scancelled training job resumes to the same weights (tools/slurm/test_slurm.sh).
test-slurm: $(STAMP)
	$(BIN)/python -m pip install -q "$$($(BIN)/python -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["slurm"])')"
	BIN=$(abspath $(BIN)) bash tools/slurm/test_slurm.sh

eval: $(STAMP)
	PATH=$(abspath $(BIN)):$$PATH $(BIN)/snakemake -j$(JOBS) results/eval

# make release-model: train (if needed) and write the release model (results/release/model.npz) of RELEASE_CONFIG
# (default config.yaml: the public files; config/shared.yaml reads the same files from ../shared/mocap);
# make bundle-model: copy it into the package as the model stylize uses without --model (reslgan/inference/model.npz).
RELEASE_CONFIG ?= config.yaml

release-model: $(STAMP)
	PATH=$(abspath $(BIN)):$$PATH $(BIN)/snakemake -j$(JOBS) results/release/model.npz --configfile $(RELEASE_CONFIG)

bundle-model:
	test -f results/release/model.npz || { echo "no results/release/model.npz: run make release-model first"; exit 2; }
	cp results/release/model.npz reslgan/inference/model.npz

# make blender-addon: dist/reslgan_blender.zip, the Blender add-on (4.2+; docs/blender.md): the add-on, the inference
# part of reslgan, the bundled model and PyYAML, nothing Blender's Python lacks (tools/build_blender_addon.py).
blender-addon: $(STAMP)
	$(BIN)/python tools/build_blender_addon.py -o dist/reslgan_blender.zip

lint: $(STAMP)
	PATH=$(abspath $(BIN)):$$PATH $(BIN)/snakemake --lint

bench: $(STAMP)
	$(BIN)/python bench/parse.py
	$(BIN)/python bench/train_step.py
	$(BIN)/python bench/stylize.py
	$(BIN)/python bench/stream.py

clean:
	rm -rf data results logs benchmarks .snakemake dist
