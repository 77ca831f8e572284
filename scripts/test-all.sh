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
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "maturin>=1.8,<2" "pytest>=8" "hypothesis>=6" "numpy>=1.24" "mypy>=1.10"
# Builds the extension (release, abi3) from pyproject.toml; the `plot` extra brings matplotlib so
# rpp.plot is tested too, the `ray` extra Ray so rpp.distributed is.
.venv/bin/python -m pip install --quiet ".[plot,ray]"
.venv/bin/python -m pytest -q tests
