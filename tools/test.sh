#!/usr/bin/env bash
# Runs every test of sprayplan on a fresh machine: installs what it needs
# (a Python virtual environment with pymavlink and pytest), then
# cargo fmt --check, cargo clippy -D warnings, cargo test --release, and the pytest
# end-to-end suite against the release binary and the mock autopilot.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV="${SPRAYPLAN_VENV:-.venv}"
started=$SECONDS
step() { printf '\n==> [%ss] %s\n' "$((SECONDS - started))" "$*"; }

step "python environment ($VENV)"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --disable-pip-version-check -q -r sitl_tests/requirements.txt

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --all-targets --quiet -- -D warnings

step "cargo test --release"
# Tests run in the release profile (with overflow checks, see Cargo.toml):
# the code they test is the code an operator runs, and the build is shared
# with the release binary the end-to-end suite drives.
# Property tests draw their cases from a fixed seed here, so a CI run is
# reproducible; set PROPTEST_RNG_SEED yourself (or unset it in a plain
# `cargo test`) to explore new cases. Failures found that way are kept in
# proptest-regressions/ and replayed first on every run.
PROPTEST_RNG_SEED="${PROPTEST_RNG_SEED:-20261214}" cargo test --release --quiet

step "cargo build --release"
cargo build --release --quiet

step "pytest sitl_tests"
# Three workers (pytest-xdist): most of the suite waits on mock vehicles
# flying in real time, not on the CPU (serial: about 5 minutes; 3 workers:
# about 2.5 on the 2-core machine). Every test binds its own ports.
SPRAYPLAN_BIN="$PWD/target/release/sprayplan" "$VENV/bin/python" -m pytest -q -p no:cacheprovider -n "${PYTEST_WORKERS:-3}" sitl_tests

step "done"
