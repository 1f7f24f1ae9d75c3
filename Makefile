# The README's two commands. Both run the whole set-up first (idempotent, fast when nothing changed).
.PHONY: setup run test bench container

setup:
	@bash scripts/setup.sh

run: setup
	.venv/bin/visreuse run $(SPEC)

test: setup
	.venv/bin/python -m pytest -q $(PYTEST_ARGS)

bench: setup
	.venv/bin/visreuse bench

# Build the image and run the batch and a short test selection in it (podman where no Docker engine runs).
container:
	@bash scripts/container_check.sh $(SPEC)
