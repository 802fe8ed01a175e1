# alight's entry points. `make run` and `make test` install the Debian packages first
# (deploy/install-deps.sh does nothing when they are all present).

CARGO ?= cargo
TARGET_DIR ?= $(or $(CARGO_TARGET_DIR),target)
# Extra arguments for `make run`, e.g.
# `make run ARGS="--scenario config/scenarios/visual-168m.toml"`.
ARGS ?=

.PHONY: deps build run test api-fuzz fmt clippy bench

deps:
	bash deploy/install-deps.sh

build: deps
	$(CARGO) build --release

# alight's main job: the onboard service on the simulated drone, at http://127.0.0.1:8080
# (it prints the URL and the token to log in with).
run: build
	$(TARGET_DIR)/release/alight serve $(ARGS)

test: deps
	TARGET_DIR=$(TARGET_DIR) bash tests/mavlink/venv.sh >/dev/null
	$(CARGO) test --workspace
	$(MAKE) --no-print-directory api-fuzz
	$(MAKE) --no-print-directory clippy
	$(CARGO) fmt --all -- --check

# Schemathesis (from PyPI, in a virtual environment under $(TARGET_DIR)/api-fuzz) against
# `alight serve` on the simulated drone: every phase and check, a fixed seed, under a minute.
# `cargo test --workspace --no-run` builds the binary with the test build's features (a no-op
# after `cargo test --workspace`); `cargo build -p alight` would rebuild most of the workspace
# with other features.
api-fuzz: deps
	$(CARGO) test --workspace --no-run
	TARGET_DIR=$(TARGET_DIR) tests/api-fuzz/run.sh $(TARGET_DIR)/debug/alight

fmt:
	$(CARGO) fmt --all

# The workspace with default features: the on-drone build's set (deploy/FLYING.md) less the
# SDK. The opt-in kornia peer: `cargo clippy -p alight --features kornia-peer`.
clippy:
	$(CARGO) clippy --workspace --all-targets -- -D warnings

bench:
	$(CARGO) bench --workspace
