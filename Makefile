# hev_em: set-up, build and test. Everything lands inside this checkout:
# .venv/ (Python + ROS 2 Jazzy wheels), build/ install/ log/ (colcon), .stamps/.
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
.DEFAULT_GOAL := help

ROOT   := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
PYTHON ?= python3
VENV   := $(ROOT)/.venv
VPY    := $(VENV)/bin/python
STAMPS := $(ROOT)/.stamps

# DDS never leaves loopback, whoever calls make.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp

# Stamps only say something while what they stand for exists: a removed .venv or install/
# makes the next `make setup` redo that part.
ifeq ($(wildcard $(VPY)),)
  $(shell rm -f "$(STAMPS)/venv" "$(STAMPS)/pip" "$(STAMPS)/build")
endif
ifeq ($(wildcard $(ROOT)/install/setup.bash),)
  $(shell rm -f "$(STAMPS)/build")
endif

REQUIREMENTS := $(wildcard $(ROOT)/requirements/*.txt)
# Inputs of the colcon build. Python sources are not among them: hev_em is built with
# --symlink-install (setup.py develop), so edits to .py files need no rebuild.
BUILD_INPUTS := $(ROOT)/package.xml $(ROOT)/setup.py $(ROOT)/setup.cfg $(ROOT)/resource/hev_em \
                $(shell find $(ROOT)/msg_defs -type f 2>/dev/null) $(wildcard $(ROOT)/config/*.yaml) \
                $(wildcard $(ROOT)/launch/*.launch.py)
# The pure core (README.md, "Architecture"): checked by mypy.
CORE_PACKAGES := bag cycles model strategy sim messages dp analysis
MYPY_PATHS := $(addprefix hev_em/,$(CORE_PACKAGES)) hev_em/api.py hev_em/share.py

COLCON_PATHS := "$(ROOT)" "$(ROOT)/msg_defs"
COLCON_ARGS  := --cmake-args -DPython3_EXECUTABLE="$(VPY)" -DBUILD_TESTING=OFF
COLCON_BUILD = colcon build --paths $(COLCON_PATHS) --symlink-install $(COLCON_ARGS)

# A plain (copying) build, the layout of an apt or .deb install, into $(PLAIN_DIR) (build/,
# install/, log/; the checkout is not written). test/install builds hev_em alone this way
# (PLAIN_PATHS=<checkout>), on the hev_em_msgs of the environment it runs in.
PLAIN_DIR   ?= $(ROOT)/out/plain
PLAIN_PATHS ?= $(COLCON_PATHS)

.PHONY: help setup build plain-build test lint typecheck pytest demo clean distclean

help:
	@echo "make setup   create .venv, install the pinned wheels, build the workspace (idempotent)"
	@echo "make test    set up, then ruff, mypy and pytest"
	@echo "make demo    set up, run the ROS closed loop on NEDC, record it, compare with DP"
	@echo "make plain-build  a copying colcon build into PLAIN_DIR (default out/plain)"
	@echo "make clean   remove build/ install/ log/ (distclean: also .venv and .stamps)"
	@echo "then: source ./env.sh"

setup: $(STAMPS)/build

$(STAMPS)/venv:
	@mkdir -p "$(STAMPS)"
	@$(PYTHON) -c 'import sys; v = sys.version_info[:2]; \
	  sys.exit(0 if v == (3, 11) else "Python 3.11 is needed (the pins are for it), got %d.%d; set PYTHON=" % v)'
	$(PYTHON) -m venv "$(VENV)"
	@touch "$(VENV)/COLCON_IGNORE"
	@touch "$@"

$(STAMPS)/pip: $(STAMPS)/venv $(REQUIREMENTS) $(ROOT)/tools/setup_ros.py
	"$(VPY)" -m pip install --quiet --disable-pip-version-check \
	  -r "$(ROOT)/requirements/dev.txt" -r "$(ROOT)/requirements/ray.txt" \
	  -c "$(ROOT)/requirements/lock.txt" \
	  2>&1 | { grep -v "^WARNING: Location 'file:" || true; }
	"$(VPY)" "$(ROOT)/tools/setup_ros.py"
	@touch "$@"

$(STAMPS)/build: $(STAMPS)/pip $(BUILD_INPUTS)
	cd "$(ROOT)" && source "$(VENV)/bin/activate" \
	  && export AMENT_PREFIX_PATH="$(VENV)" CMAKE_PREFIX_PATH="$(VENV)" \
	  && $(COLCON_BUILD)
	@touch "$@"

build:
	@rm -f "$(STAMPS)/build"
	@$(MAKE) --no-print-directory setup

plain-build: $(STAMPS)/pip
	@mkdir -p "$(PLAIN_DIR)"
	cd "$(PLAIN_DIR)" && source "$(VENV)/bin/activate" \
	  && colcon --log-base "$(PLAIN_DIR)/log" build --paths $(PLAIN_PATHS) \
	     --build-base "$(PLAIN_DIR)/build" --install-base "$(PLAIN_DIR)/install" $(COLCON_ARGS)

lint: setup
	cd "$(ROOT)" && "$(VENV)/bin/ruff" check . && "$(VENV)/bin/ruff" format --check .

typecheck: setup
	cd "$(ROOT)" && "$(VENV)/bin/mypy" $(MYPY_PATHS)

pytest: setup
	cd "$(ROOT)" && source "$(ROOT)/env.sh" && python -m pytest $(PYTEST_ARGS)

# All three checks run even when one fails (so one run shows every problem); any failure,
# including pytest's exit code 5 for "no tests collected", fails the target.
test: setup
	@failed=""; \
	$(MAKE) --no-print-directory lint || failed="$$failed lint"; \
	$(MAKE) --no-print-directory typecheck || failed="$$failed typecheck"; \
	$(MAKE) --no-print-directory pytest || failed="$$failed pytest"; \
	if [ -n "$$failed" ]; then echo "make test: FAILED:$$failed" >&2; exit 1; fi; \
	echo "make test: lint, typecheck and pytest passed"

# The main job: the ROS graph (plant_sim_node, em_node, mcap_logger_node) in one process on
# NEDC with the default P-HEV as the paper idealises it (free engine starts,
# hev_em/model/paper.py), recorded to MCAP; then the comparison with DP from the
# recording alone, the Fig.-5 plot, and the Table-III study.
DEMO_DIR ?= $(ROOT)/out/demo
demo: setup
	@rm -rf "$(DEMO_DIR)" && mkdir -p "$(DEMO_DIR)"
	cd "$(ROOT)" && source "$(ROOT)/env.sh" \
	  && python -m hev_em.model.paper config/p_hev_midsize.yaml "$(DEMO_DIR)/p_hev_paper.yaml" \
	  && bringup --cycle nedc --strategy ecms-pi --vehicle "$(DEMO_DIR)/p_hev_paper.yaml" \
	     --record "$(DEMO_DIR)/nedc_closed_loop.mcap" --json > "$(DEMO_DIR)/bringup.json" \
	  && echo "== closed loop on NEDC recorded to $(DEMO_DIR)/nedc_closed_loop.mcap" \
	  && hev-em compare "$(DEMO_DIR)/nedc_closed_loop.mcap" --out "$(DEMO_DIR)" \
	  && echo "== Table III (offline, same model)" \
	  && hev-em table3 --cycle nedc --out "$(DEMO_DIR)/table3" \
	  && echo "== wrote $(DEMO_DIR)/fig5.png (recorded run and DP), $(DEMO_DIR)/table3/fig5.png"

clean:
	rm -rf "$(ROOT)/build" "$(ROOT)/install" "$(ROOT)/log" "$(STAMPS)/build"

distclean: clean
	rm -rf "$(VENV)" "$(STAMPS)"
