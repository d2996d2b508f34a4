# swarmforage: `make demo` runs the main job, `make test` type-checks src/ (mypy) and runs the tests,
# `make test-fast` the tests not marked slow.
# Both create and use the project's virtual environment (.venv) by themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install install-rl-train demo test test-fast bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[all,test]'
	touch $(STAMP)

# The rl-train extra for examples/rl (PPO) and its test: Stable-Baselines3 on PyTorch, the
# CPU-only build where the package index has it (TORCH_CPU; PyPI's default torch brings gigabytes
# of CUDA libraries, installed only as the fallback). Without this, tests/test_envs_example.py skips.
TORCH_CPU ?= torch==2.13.0+cpu
RL_STAMP := $(VENV)/.installed-rl-train
install-rl-train: $(RL_STAMP)

$(RL_STAMP): $(STAMP)
	$(BIN)/python -m pip install -q '$(TORCH_CPU)' || $(BIN)/python -m pip install -q 'torch>=2.3'
	$(BIN)/python -m pip install -q -e '.[all,test,rl-train]'
	touch $(RL_STAMP)

demo: install
	$(BIN)/swarmforage demo

test: install
	$(BIN)/mypy src
	$(BIN)/python -m pytest -q

# the quick subset (< 2 min on a warm numba cache): everything but the tests marked slow (tests/conftest.py)
test-fast: install
	$(BIN)/python -m pytest -q -m "not slow"

bench: install
	$(BIN)/swarmforage bench

clean:
	rm -rf $(VENV) build src/*.egg-info
