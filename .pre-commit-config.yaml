# Checks before a commit: `pip install ".[test]" && pre-commit install` once, then they run on
# every `git commit`; `.ci/run` runs them on every file (`pre-commit run --all-files`). Local hooks
# of tools the test extra installs: nothing is fetched.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff (lint)
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi, jupyter]
      - id: ruff-format
        name: ruff (format)
        entry: ruff format --force-exclude --check
        language: system
        types_or: [python, pyi]
      - id: trailing-whitespace
        name: trailing whitespace
        entry: trailing-whitespace-fixer
        language: system
        types: [text]
        exclude: ^tests/golden/
      - id: end-of-file
        name: files end in one newline
        entry: end-of-file-fixer
        language: system
        types: [text]
        exclude: ^tests/golden/
      - id: check-toml
        name: TOML files parse
        entry: check-toml
        language: system
        types: [toml]
