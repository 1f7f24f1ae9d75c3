# The README's two commands. Both run the whole set-up first (idempotent, fast when nothing changed).
.PHONY: setup run test bench lint format container

setup:
	@bash scripts/setup.sh

run: setup
	.venv/bin/visreuse run $(SPEC)

test: setup
	.venv/bin/python -m pytest -q $(PYTEST_ARGS)

bench: setup
	.venv/bin/visreuse bench

# Static checks: ruff (lint, then formatting) and mypy on pipeline/ and reports/ (pyproject.toml),
# then no function over 120 lines in pipeline/, renderers/, reports/ (Python, C++, GLSL), and no
# repository path named in a document or a comment that does not exist.
lint: setup
	.venv/bin/ruff check .
	.venv/bin/ruff format --check .
	.venv/bin/mypy
	.venv/bin/python scripts/check_function_length.py
	.venv/bin/python scripts/check_repo_paths.py

# Rewrites files: import order and formatting, what `lint` asks for.
format: setup
	.venv/bin/ruff check --select I --fix .
	.venv/bin/ruff format .

# Build the image and run the batch and a short test selection in it (podman where no Docker engine runs).
container:
	@bash scripts/container_check.sh $(SPEC)
