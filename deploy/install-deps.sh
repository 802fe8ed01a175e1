#!/usr/bin/env bash
# Installs the Debian packages alight needs to build, test and run, and checks that a Rust
# toolchain is there. Idempotent: when every package is installed it touches nothing (no apt,
# no network); otherwise it runs `apt-get update` once and installs only what is missing.
# Works as root or through sudo, on Debian 12 (amd64) and Raspberry Pi OS bookworm (arm64).
set -euo pipefail

# One package per line, with the part of alight that needs it. To add one, add a line.
PACKAGES=(
    build-essential   # C compiler and make: C shims of alight-psdk, this repository's Makefile
    pkg-config        # build scripts find system libraries through it
    clang             # binding generators of the opencv crate and ffmpeg-sys-next
    libclang-dev      # their libclang
    libapriltag-dev   # alight-vision: the AprilTag detector (libapriltag >= 3.1)
    libopencv-dev     # alight-vision, alight-sim: OpenCV 4 (imgproc, imgcodecs, videoio, calib3d)
    libavcodec-dev    # alight-psdk feature `video`: H.264 live-view decoding (FFmpeg)
    libavformat-dev   # alight-psdk feature `video`
    libavutil-dev     # alight-psdk feature `video`
    chromium          # tests/browser: dashboard tests in headless Chromium
    chromium-driver   # tests/browser: chromedriver
    python3-venv      # tests/api-fuzz: a virtual environment for Schemathesis (from PyPI)
)

# Oldest Rust the workspace builds with (Cargo.toml `rust-version`).
RUST_MIN_MINOR=89

say() { printf 'install-deps: %s\n' "$*"; }
die() { printf 'install-deps: error: %s\n' "$*" >&2; exit 1; }

command -v dpkg-query >/dev/null 2>&1 \
    || die "dpkg-query not found: this script supports Debian 12 and Raspberry Pi OS bookworm only"

installed() {
    [[ "$(dpkg-query -W -f='${db:Status-Abbrev}' "$1" 2>/dev/null || true)" == ii* ]]
}

missing=()
for pkg in "${PACKAGES[@]}"; do
    installed "$pkg" || missing+=("$pkg")
done

if ((${#missing[@]} == 0)); then
    say "all ${#PACKAGES[@]} Debian packages present"
else
    if ((EUID == 0)); then
        as_root=()
    elif command -v sudo >/dev/null 2>&1; then
        as_root=(sudo)
    else
        die "missing packages (${missing[*]}) and not root, and sudo is not installed"
    fi
    say "installing ${missing[*]}"
    "${as_root[@]}" apt-get update
    "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y "${missing[@]}"
    for pkg in "${missing[@]}"; do
        installed "$pkg" || die "package $pkg is still not installed"
    done
    say "installed ${#missing[@]} package(s)"
fi

rustup_hint="install Rust 1.${RUST_MIN_MINOR} or newer with rustup (https://rustup.rs), then open a new shell"
command -v cargo >/dev/null 2>&1 || die "cargo not found: $rustup_hint"
command -v rustc >/dev/null 2>&1 || die "rustc not found: $rustup_hint"
rust_version="$(rustc --version | awk '{print $2}')"
rust_minor="$(printf '%s' "$rust_version" | cut -d. -f2)"
if [[ "$rust_version" != 1.* ]] || ! [[ "$rust_minor" =~ ^[0-9]+$ ]] \
    || ((rust_minor < RUST_MIN_MINOR)); then
    die "rustc $rust_version is too old (Debian's own rustc is 1.63): $rustup_hint"
fi
say "rustc $rust_version, $(cargo --version)"
