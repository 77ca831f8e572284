#!/usr/bin/env bash
# Runs every test of the project, Rust and Python, from a clean checkout.
# Python tests run in their own virtual environment (.venv), which this script creates.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== Rust tests"
cargo test --workspace --release --locked

echo "== Python tests"
# The CLI binary, for the test that compares `rpp.plan(...).to_json()` with `rpp plan -o` (reuses
# the release artifacts of the Rust tests).
cargo build --release --locked -p rpp-cli
target_dir="${CARGO_TARGET_DIR:-target}"
case "$target_dir" in /*) ;; *) target_dir="$PWD/$target_dir" ;; esac
export RPP_BIN="$target_dir/release/rpp"
# The viewer's browser test (tests/test_viz.py) opens its HTML in Debian's chromium, headless, driven
# by chromedriver. Installed when missing; once present the test may not skip (RPP_REQUIRE_BROWSER).
if ! { command -v chromium && command -v chromedriver; } >/dev/null; then
  sudo=""
  if [ "$(id -u)" != 0 ]; then sudo="sudo -n"; fi
  if command -v apt-get >/dev/null; then
    $sudo apt-get update -qq || true
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium chromium-driver \
      || echo "warning: could not install chromium; the browser test will skip"
  fi
fi
if { command -v chromium && command -v chromedriver; } >/dev/null; then export RPP_REQUIRE_BROWSER=1; fi
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "maturin>=1.8,<2" "pytest>=8" "hypothesis>=6" "numpy>=1.24" "mypy>=1.10" "selenium>=4.10,<5"
# Builds the extension (release, abi3) from pyproject.toml; the `plot` extra brings matplotlib so
# rpp.plot is tested too, the `viz` extra Plotly for rpp.viz, the `ray` extra Ray for rpp.distributed.
.venv/bin/python -m pip install --quiet ".[plot,viz,ray]"
.venv/bin/python -m pytest -q tests
