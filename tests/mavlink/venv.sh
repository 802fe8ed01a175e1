#!/usr/bin/env bash
# The Python environment of the MAVLink conformance tests (backend/alight-mavlink/tests):
# pymavlink from PyPI in a virtual environment under $TARGET_DIR/pymavlink, made again only when
# the pinned version changes or it is broken. `make test` runs it before `cargo test`.
#
# Usage: tests/mavlink/venv.sh    (prints the environment's python)
set -euo pipefail

PYMAVLINK_VERSION=2.4.50

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
target="${TARGET_DIR:-${CARGO_TARGET_DIR:-$repo/target}}"
case "$target" in /*) ;; *) target="$repo/$target" ;; esac
venv="$target/pymavlink/venv"

python3 -c 'import venv, ensurepip' 2>/dev/null || {
    echo "mavlink venv: python3 with venv is needed (Debian: python3-venv, see deploy/install-deps.sh)" >&2
    exit 1
}
if [[ "$(cat "$venv/.pinned" 2>/dev/null || true)" != "$PYMAVLINK_VERSION" ]] \
    || ! "$venv/bin/python" -c 'import pymavlink.dialects.v20.common' >/dev/null 2>&1; then
    rm -rf "$venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check "pymavlink==$PYMAVLINK_VERSION"
    echo "$PYMAVLINK_VERSION" > "$venv/.pinned"
fi
echo "$venv/bin/python"
