# Shared variables and the set-up targets (Debian packages, the Python venv).
BUILD   ?= build
OUT     ?= out
VENV    ?= .venv
PY      := $(VENV)/bin/python
PYTEST  := $(VENV)/bin/pytest
HOSTCC  ?= gcc

# The base layer every C layer includes (pcw_status_t): firmware/base.
BASE_INC := -Ifirmware/base/include
BASE_HDR := $(wildcard firmware/base/include/pcw/*.h)

# Flags every C file of the project builds with, host and target alike.
CWARN   := -std=c11 -Wall -Wextra -Wconversion -Wdouble-promotion -Wshadow -Werror
HOST_CFLAGS := $(CWARN) -O2 -g -fPIC

# Fragments append to these.
ALL_TARGETS :=
TEST_STEPS  :=
BENCH_STEPS :=
BENCH_DEPS  :=

.PHONY: deps venv

# Debian packages: scripts/apt-packages.txt, installed only when one is missing.
DEPS_STAMP := $(BUILD)/.deps-stamp
deps: $(DEPS_STAMP)
$(DEPS_STAMP): scripts/install-deps.sh scripts/apt-packages.txt
	@bash scripts/install-deps.sh scripts/apt-packages.txt
	@mkdir -p $(@D) && touch $@

# Python: one editable install of the project (pyproject.toml) into .venv.
VENV_STAMP := $(VENV)/.pcw-stamp
venv: $(VENV_STAMP)
$(VENV_STAMP): pyproject.toml | $(DEPS_STAMP)
	@echo "==> make venv: the Python environment $(VENV) (pip install -e '.[dev]', pyproject.toml)"
	@test -x $(PY) || python3 -m venv $(VENV)
	@$(PY) -m pip install -q --upgrade pip
	@$(PY) -m pip install -q -e '.[dev]'
	@touch $@
