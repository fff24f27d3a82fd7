# The lint gate of `make lint` as pre-commit hooks (`pip install pre-commit && pre-commit install`).
# Local hooks: they run the pinned tools of the project's .venv (`make venv` first), so the hooks
# and CI check with the same versions and nothing is fetched.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy (the package)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        files: ^cdpr_reconfig_ros/
