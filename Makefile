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

CLI := $(VENV)/bin/cdpr-reconfig
ROBOT := --robot config/copacabana.yaml
C_INIT := 1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8
C_FIN := 8:1,4:2,5:3,7:4,16:5,12:6,13:7,15:8

.PHONY: all venv bootstrap test test-fast lint format demo bench clean
all: test

venv bootstrap: $(STAMP)

$(STAMP):
	bash tools/bootstrap.sh

# Bytecode is written for the test runs even where PYTHONDONTWRITEBYTECODE is set (as in some CI
# images): the suite starts about 150 node and command processes, each of which would otherwise
# compile the package from source (0.2 s of CPU each), and every worker would rewrite the test
# modules' asserts again. The package is compiled once up front (only what changed).
PYC := env -u PYTHONDONTWRITEBYTECODE
COMPILE := $(PYC) $(VPY) -m compileall -q cdpr_reconfig_ros

# The whole suite, test/lib and test/ros, on parallel pytest-xdist workers (each its own ROS domain,
# see test/conftest.py): the DDS tests mostly wait, so more workers than cores pay off.
TEST_WORKERS ?= 4
test: $(STAMP)
	$(COMPILE)
	$(ROS_ENV) $(PYC) $(VPY) -m pytest test -q -n $(TEST_WORKERS) --dist loadgroup

# The library tests alone, test/lib: no DDS, no node processes (those are in test/ros; conftest marks
# the users of its ROS fixtures `ros` and refuses a test in the other directory).
test-fast: $(STAMP)
	$(COMPILE)
	$(ROS_ENV) $(PYC) $(VPY) -m pytest test/lib -q -n 2

# The lint gate (CI runs it before the tests): ruff's rules, its formatter, mypy and the import
# contracts of pyproject.toml (layers, no cycle; lint-imports), zero findings.
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	$(ROS_ENV) $(VENV)/bin/lint-imports --no-cache

# Apply the formatter and ruff's safe fixes.
format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# The paper's scenario (Sec. 5) on the reference robot: criterion, workspaces, both experiments.
demo: $(STAMP)
	@mkdir -p out
	@echo "== C_init at r_init (paper Eq. 27)"; $(ROS_ENV) $(CLI) check $(ROBOT) --cables $(C_INIT) --position 1.35,2,1.83
	@echo; echo "== C_init at r_fin"; $(ROS_ENV) $(CLI) check $(ROBOT) --cables $(C_INIT) --position 4.05,2,1.83
	@echo; echo "== minimal-stable workspace of C_init -> out/w_init.stl"
	@$(ROS_ENV) $(CLI) workspace $(ROBOT) --cables $(C_INIT) --output out/w_init.stl
	@echo; echo "== minimal-stable workspace of C_fin -> out/w_fin.stl"
	@$(ROS_ENV) $(CLI) workspace $(ROBOT) --cables $(C_FIN) --output out/w_fin.stl
	@echo; echo "== experiment 1 (m_max 12), paper poses"; $(ROS_ENV) $(CLI) plan $(ROBOT) --scenario experiment_1
	@echo; echo "== experiment 2 (m_max 8), paper poses"; $(ROS_ENV) $(CLI) plan $(ROBOT) --scenario experiment_2
	@echo; echo "== experiment 2 (m_max 8), --auto-pose"; $(ROS_ENV) $(CLI) plan $(ROBOT) --scenario experiment_2 --auto-pose
	@echo; echo "== goal given as a pose: C_init at r_init to (4.5, 1, 1), the planner chooses C_fin"; $(ROS_ENV) $(CLI) plan $(ROBOT) --initial $(C_INIT) --initial-position 1.35,2,1.83 --final-position 4.5,1,1 --max-cables 12
	@echo; echo "== over ROS 2: planner_node + winch_sim_node, experiment 1 and a goal by pose requested and executed"
	@$(ROS_ENV) CLI=$(CLI) bash tools/demo_ros.sh

# docs/nodes.md, the nodes' topics, services, actions and parameters, from their endpoint tables and
# parameter specs (test/lib/test_node_reference.py fails when the page is not what this makes).
.PHONY: node-reference
node-reference: $(STAMP)
	$(ROS_ENV) $(VPY) -m cdpr_reconfig_ros.nodes.reference docs/nodes.md

# The user documentation, docs/ -> docs/_build/html: Sphinx with MyST pages and the library's API
# from its docstrings (autosummary over the whole package: the build imports every module, the nodes
# too). Warnings are errors, every cross-reference must resolve (-n), and every page is read anew
# (-E), so an earlier build hides no warning. CI builds it after the lint gate.
.PHONY: docs
docs: $(STAMP)
	$(ROS_ENV) $(VPY) -m sphinx -E -j auto -b html -n -W --keep-going -q docs docs/_build/html -d docs/_build/doctrees
	@echo "docs: docs/_build/html/index.html"

bench: $(STAMP)
	$(ROS_ENV) shopt -s nullglob; files=(bench/bench_*.py); \
	if [ $${#files[@]} -eq 0 ]; then echo "no bench/bench_*.py scripts" >&2; exit 1; fi; \
	for f in "$${files[@]}"; do echo "== $$f"; $(VPY) "$$f"; done

clean:
	rm -rf .venv build install log out .pytest_cache docs/_build docs/_api
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

# Mutation testing of the core modules with mutmut (not in CI: hours on 2 cores). The modules to
# mutate, the runner (the library tests, test/lib) and the tool's settings are in pyproject.toml
# [tool.mutmut]; mutmut and its dependencies are pinned here and installed by this target only
# (nothing else needs them; click, rich and markdown-it-py come with the venv). MODULES=planning.motion,cell.plant
# mutates only those modules, named from the package down (default: all core
# modules); results accumulate in mutants/ and the table printed at the end counts them per
# module. Runs at nice 19, at most MUTATION_TIMEOUT s.
.PHONY: mutation
MUTMUT_PINS := mutmut==3.10.0 libcst==1.9.0 linkify-it-py==2.2.1 mdit-py-plugins==0.7.0 platformdirs==4.15.0 \
	setproctitle==1.3.8 textual==8.2.8
MODULES ?=
MUTATION_TIMEOUT ?= 21600
comma := ,
mutation: $(STAMP)
	$(VPY) -m pip install -q -c constraints.txt $(MUTMUT_PINS)
	$(ROS_ENV) nice -n 19 timeout $(MUTATION_TIMEOUT) $(VENV)/bin/mutmut run --max-children 2 \
		$(foreach m,$(subst $(comma), ,$(MODULES)),'cdpr_reconfig_ros.$(m).*')
	@echo "== mutants per module and status"
	@$(VENV)/bin/mutmut results --all true \
		| sed -nE 's/^ *cdpr_reconfig_ros\.([a-z_.]+)\.[^.:]*: (.*)$$/\1\t\2/p' | sort | uniq -c
