# The README's two commands. Both run the whole set-up first (idempotent, fast when nothing changed).
.PHONY: setup run test bench

setup:
	@bash scripts/setup.sh

run: setup
	.venv/bin/visreuse run $(SPEC)

test: setup
	.venv/bin/python -m pytest -q $(PYTEST_ARGS)

bench: setup
	.venv/bin/visreuse bench
