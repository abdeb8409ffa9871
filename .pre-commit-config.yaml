# `pre-commit install` runs these before each commit, as .ci/run does first. Local hooks on the
# tools that `pip install -e ".[lint]"` brings, so pre-commit downloads nothing.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: mypy
        name: mypy
        entry: mypy
        language: system
        types_or: [python, pyi]
        pass_filenames: false  # the files, flags and strict cores are in pyproject.toml
