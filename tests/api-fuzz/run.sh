#!/usr/bin/env bash
# The API fuzz run of `make test`: Schemathesis against `alight serve` on the simulated drone,
# with the token; every phase, every check, a fixed seed, a bounded time.
# Fails on any Schemathesis failure; its output ends with how to reproduce each one.
#
# Usage: tests/api-fuzz/run.sh [ALIGHT_BINARY]   (default: $TARGET_DIR/debug/alight)
# The virtual environment (Schemathesis from PyPI) and the run's files live under
# $TARGET_DIR/api-fuzz; the environment is reused while the pinned version stays the same.
set -euo pipefail

SCHEMATHESIS_VERSION=4.32.5
# The same seed gives the same test cases; `SEED=N tests/api-fuzz/run.sh` tries others.
SEED=${SEED:-17}
# Test cases per operation and phase; the whole run takes well under a minute on 2 cores.
MAX_EXAMPLES=${MAX_EXAMPLES:-200}
# Seconds: each request's timeout, the time every answer must come within, and the deadline
# for the service to answer /healthz after it starts.
REQUEST_TIMEOUT=10
MAX_RESPONSE_TIME=5
START_DEADLINE=60

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
here="$repo/tests/api-fuzz"
target="${TARGET_DIR:-${CARGO_TARGET_DIR:-$repo/target}}"
case "$target" in /*) ;; *) target="$repo/$target" ;; esac
binary="${1:-$target/debug/alight}"
work="$target/api-fuzz"
venv="$work/venv"

say() { printf 'api-fuzz: %s\n' "$*"; }
die() { printf 'api-fuzz: error: %s\n' "$*" >&2; exit 1; }

[[ -x "$binary" ]] || die "$binary not found: build it first (cargo build -p alight)"
python3 -c 'import venv, ensurepip' 2>/dev/null \
    || die "python3 with venv is needed (Debian: python3-venv, see deploy/install-deps.sh)"

# The virtual environment: made again when the pinned version changes or it is broken.
st="$venv/bin/schemathesis"
if [[ "$(cat "$venv/.pinned" 2>/dev/null || true)" != "$SCHEMATHESIS_VERSION" ]] \
    || ! "$st" --version >/dev/null 2>&1; then
    say "installing schemathesis $SCHEMATHESIS_VERSION in $venv"
    rm -rf "$venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check \
        "schemathesis==$SCHEMATHESIS_VERSION"
    printf '%s\n' "$SCHEMATHESIS_VERSION" >"$venv/.pinned"
fi

# The service: the shipped configuration, with flight logs written under target/ instead of the
# repository's data/ (relative paths keep resolving against the repository root).
# The last run's files stay in $run for a look after a failure.
run="$work/last-run"
rm -rf "$run"
mkdir -p "$run"
sed -e "s|^# root = \".\"|root = \"$repo\"|" \
    -e "s|^data_dir = .*|data_dir = \"$run/flights\"|" \
    "$repo/config/alight.toml" >"$run/alight.toml"
grep -q "^root = \"$repo\"" "$run/alight.toml" && grep -q "^data_dir = \"$run/flights\"" \
    "$run/alight.toml" || die "config/alight.toml changed shape: cannot redirect root and data_dir"

token="api-fuzz-$(od -An -N12 -tx1 /dev/urandom | tr -d ' \n')"
ALIGHT_TOKEN="$token" RUST_LOG="${RUST_LOG:-warn}" \
    "$binary" serve --config "$run/alight.toml" --listen 127.0.0.1:0 >"$run/serve.log" 2>&1 &
server=$!
stop() {
    kill "$server" 2>/dev/null || true
    wait "$server" 2>/dev/null || true
}
trap stop EXIT

# The banner names the port the kernel chose; then /healthz must answer 200.
url=""
deadline=$((SECONDS + START_DEADLINE))
until [[ -n "$url" ]] && curl -fsS --max-time 2 -o /dev/null "$url/healthz" 2>/dev/null; do
    kill -0 "$server" 2>/dev/null || { cat "$run/serve.log" >&2; die "alight serve exited"; }
    ((SECONDS < deadline)) || { cat "$run/serve.log" >&2; die "no answer in ${START_DEADLINE} s"; }
    [[ -n "$url" ]] || url="$(grep -om1 'http://127\.0\.0\.1:[0-9]*' "$run/serve.log" || true)"
    sleep 0.2
done
say "alight serve on $url (log: $run/serve.log)"

cmd=(
    "$st" --config-file "$here/schemathesis.toml" run "$url/api/openapi.json"
    --header "Authorization: Bearer $token"
    --phases examples,coverage,fuzzing,stateful
    --checks all
    --max-examples "$MAX_EXAMPLES"
    --seed "$SEED"
    --request-timeout "$REQUEST_TIMEOUT"
    --max-response-time "$MAX_RESPONSE_TIME"
    --workers 1
    --generation-database none
    --no-color
    --report junit,har --report-dir "$run"
)
say "${cmd[*]/$token/\$TOKEN}"
start=$SECONDS
status=0
# From $run: Schemathesis keeps what `st replay` needs in ./.schemathesis.
(cd "$run" && PYTHONPATH="$here" SCHEMATHESIS_HOOKS=hooks "${cmd[@]}") || status=$?
say "schemathesis took $((SECONDS - start)) s, exit status $status (seed $SEED)"
((status == 0)) || say "the same test cases again: SEED=$SEED $0; the service's log: $run/serve.log"
if ! kill -0 "$server" 2>/dev/null; then
    cat "$run/serve.log" >&2
    die "alight serve died during the run"
fi
exit "$status"
