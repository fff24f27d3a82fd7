# Two-command entry points: `make demo`, `make test`. Both bootstrap .venv first (see
# tools/bootstrap.sh); the bootstrap is skipped when the stamp for the current inputs exists.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
PYTHON ?= python3
export PYTHON
VENV := $(CURDIR)/.venv
export VENV
STAMP := $(shell bash tools/bootstrap.sh --stamp-path)
ROS_ENV := source tools/ros_env.sh &&
VPY := $(VENV)/bin/python

DEMO_ARGS := check --robot config/copacabana.yaml \
	--cables 1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8 --position 1.35,2,1.83

.PHONY: all venv bootstrap test demo bench clean
all: test

venv bootstrap: $(STAMP)

$(STAMP):
	bash tools/bootstrap.sh

test: $(STAMP)
	$(ROS_ENV) $(VPY) -m pytest test -q

demo: $(STAMP)
	$(ROS_ENV) $(VENV)/bin/cdpr-reconfig $(DEMO_ARGS)

bench: $(STAMP)
	$(ROS_ENV) shopt -s nullglob; files=(bench/*.py); \
	if [ $${#files[@]} -eq 0 ]; then echo "no bench/*.py scripts" >&2; exit 1; fi; \
	for f in "$${files[@]}"; do echo "== $$f"; $(VPY) "$$f"; done

clean:
	rm -rf .venv build install log .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
