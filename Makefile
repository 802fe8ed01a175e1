# alight's entry points. `make run` and `make test` install the Debian packages first
# (deploy/install-deps.sh does nothing when they are all present).

CARGO ?= cargo
TARGET_DIR ?= $(or $(CARGO_TARGET_DIR),target)
# Extra arguments for `make run`, e.g. `make run ARGS="--distance 20 --altitude 10"`.
ARGS ?=

.PHONY: deps build run test fmt clippy bench

deps:
	bash deploy/install-deps.sh

build: deps
	$(CARGO) build --release

# The main job for now: fly the landing policy in the simulated world and print it.
run: build
	$(TARGET_DIR)/release/alight demo $(ARGS)

test: deps
	$(CARGO) test --workspace
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	$(CARGO) fmt --all -- --check

fmt:
	$(CARGO) fmt --all

clippy:
	$(CARGO) clippy --workspace --all-targets -- -D warnings

bench:
	$(CARGO) bench --workspace
