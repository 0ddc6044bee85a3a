#!/usr/bin/env bash
# Runs every test of the toolkit: the Rust suite (unit, integration, CLI), then the FMU tests in fmpy.
# Creates a Python virtual environment (.venv, or $EPA_VENV) with the packages the FMU tests need.
set -euo pipefail
cd "$(dirname "$0")/.."

venv="${EPA_VENV:-.venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r tests/python/requirements.txt

echo "== Formatting (rustfmt.toml)"
if cargo fmt --version >/dev/null 2>&1; then
  cargo fmt --check
else
  echo "rustfmt is not installed: formatting not checked"
fi

echo "== Rust tests"
cargo test --locked

echo "== FMUs"
./fmu-build/build.sh

echo "== Rust co-simulation master and DAQ host on the built FMUs"
cargo test --locked --test cosim_epa -- --ignored
# One at a time: the 10 s real-time run over UDP must not share the 2 cores with the other runs.
cargo test --locked --test daq_fmu -- --ignored --test-threads=1

echo "== FMU tests (fmpy)"
if ls tests/python/test_*.py >/dev/null 2>&1; then
  "$venv/bin/python" -m pytest -q tests/python
else
  echo "no Python tests present"
fi
