# Local hooks that run the tools of the active virtual environment (install them with
# `pip install -c constraints/today.txt -c constraints/tools.txt -e ".[dev]"`), so that
# they work offline and at the versions CI pins. Set up once: `pre-commit install`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy mjsat
        # the package as a whole ([tool.mypy] files), not the staged files one by one
        entry: mypy
        language: system
        types_or: [python, pyi]
        pass_filenames: false
