#!/usr/bin/env bash
# Runs every test of the project: formatting, lints, Rust unit/integration/doc tests,
# benchmarks in test mode, the examples, and (once the Python package exists) pytest in
# a fresh virtual environment. Installs what it needs; safe to run on a fresh clone.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

if ! command -v cargo >/dev/null 2>&1; then
    echo "error: cargo not found. Install Rust (https://rustup.rs) and re-run." >&2
    exit 1
fi
if ! rustup component list --installed 2>/dev/null | grep -q '^clippy'; then
    step "installing clippy and rustfmt"
    rustup component add clippy rustfmt
fi

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (warnings are errors)"
cargo clippy --workspace --all-targets --locked -- -D warnings

# tests/live.rs watches a live grasp with a real Foxglove client (Node, @foxglove/ws-protocol).
if command -v npm >/dev/null 2>&1; then
    step "npm ci --prefix tests/live (the live test's Foxglove client)"
    npm ci --prefix tests/live --no-audit --no-fund
else
    echo "note: no npm on PATH; tests/live.rs will be skipped, saying so"
fi

step "cargo test (unit, integration, benches in test mode)"
cargo test --workspace --all-targets --locked

step "cargo test --doc"
cargo test --workspace --doc --locked

step "examples"
for example in examples/*.rs; do
    name=$(basename "$example" .rs)
    cargo run --quiet --locked --example "$name" >/dev/null
    echo "example $name ok"
done
# The Dynamixel crate on its own: its tests with only its own dependencies, its example.
cargo test --quiet --locked -p deligrasp-dynamixel --no-default-features >/dev/null
cargo run --quiet --locked -p deligrasp-dynamixel --example virtual_servos >/dev/null
echo "deligrasp-dynamixel on its own ok"
# The UR crate on its own too, and its lift against its virtual controller.
cargo test --quiet --locked -p deligrasp-ur >/dev/null
cargo run --quiet --locked -p deligrasp-ur --example lift >/dev/null
echo "deligrasp-ur on its own ok"
# The Python extension builds on the runtime, not on the CLI: none of the CLI's crates.
cli_only=$(cargo tree --locked -p deligrasp-python -e normal --prefix none |
    grep -E '^(clap|plotters|ctrlc|signal-hook|indicatif|foxglove) ' || true)
if [[ -n "$cli_only" ]]; then
    echo "error: the Python extension depends on the CLI's crates:" >&2
    echo "$cli_only" >&2
    exit 1
fi
echo "deligrasp-python without the CLI's crates ok"

if [[ -f pyproject.toml ]]; then
    step "python: fresh venv, pip install ., pytest"
    venv=$(mktemp -d)/venv
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --upgrade pip
    "$venv/bin/pip" install --quiet ".[test]"
    # ur_rtde (a real RTDE client the virtual UR controller is tested with) ships wheels
    # for some platforms only: where it has none, its tests are skipped, saying so.
    if ! "$venv/bin/pip" install --quiet --only-binary=:all: ur-rtde; then
        echo "note: no ur-rtde wheel for this platform; the ur_rtde tests will be skipped"
    fi
    # The CLI binary cargo test just built serves a virtual MAGPIE for the serial tests.
    DELIGRASP_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/deligrasp" \
        "$venv/bin/python" -m pytest -q tests/python

    # Last: it rebuilds the binary with the feature. The embedded interpreter is this
    # venv's Python (numpy from the package's dependencies), linked to its libpython.
    step "embedded-Python perception (--features embed-python)"
    pyvar() { "$venv/bin/python" -c "import sysconfig; print(sysconfig.get_config_var('$1') or '')"; }
    libpython="$(pyvar LIBDIR)/$(pyvar LDLIBRARY)"
    if [[ ! -e "$libpython" ]] && command -v apt-get >/dev/null 2>&1 && [[ $(id -u) == 0 ]]; then
        echo "installing python3-dev for $libpython"
        apt-get install -y -qq python3-dev >/dev/null || true
    fi
    if [[ -e "$libpython" ]]; then
        site=$("$venv/bin/python" -c 'import site; print(site.getsitepackages()[0])')
        PYO3_PYTHON="$venv/bin/python" PYTHONPATH="$site" \
            cargo test --quiet --locked --features embed-python --test perception_py
    else
        echo "note: no $libpython (install python3-dev): the embedded-Python tests are skipped"
    fi
fi

step "all tests passed"
