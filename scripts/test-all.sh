#!/usr/bin/env bash
# Runs every test of the project, Rust and Python, from a clean checkout.
# Python tests run in their own virtual environment (.venv), which this script creates.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== Rust tests"
cargo test --workspace --release --locked

echo "== Python tests"
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "maturin>=1.8,<2" "pytest>=8" "hypothesis>=6" "numpy>=1.24"
.venv/bin/python -m pip install --quiet .
.venv/bin/python -m pytest -q tests
