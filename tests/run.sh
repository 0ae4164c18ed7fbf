#!/usr/bin/env bash
# The project's test command (README "Run the tests"; CI runs exactly this).
# Installs what the tests need on a fresh machine - a Python venv with the pinned independent
# peers (numpy, rosbags, mcap, mcap-ros2-support, scikit-learn, cyclonedds), Debian's iptables
# for the link-fault tests - then checks
# formatting and lints, builds the node executables (the DDS tests start them as separate
# processes) and runs the whole test suite. The peer checks are part of the suite and fail,
# never skip, without the venv.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --disable-pip-version-check --quiet -r tests/peers/requirements.txt
export ASV_PYTHON="$PWD/.venv/bin/python"
# The link-fault tests (tests/dds.rs) drop packets at random with iptables-legacy inside their
# network namespaces (this kernel has no netem): Debian's iptables package.
if ! command -v iptables-legacy >/dev/null; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get install -y --no-install-recommends iptables >/dev/null 2>&1 ||
        { $sudo apt-get update -qq && $sudo apt-get install -y --no-install-recommends iptables >/dev/null; } ||
        { echo "tests/run.sh: could not install Debian's iptables (iptables-legacy) for the link-fault tests" >&2; exit 1; }
fi
# No incremental caches: they are of no use to a one-off run and cost disk (a CI machine's filled).
export CARGO_INCREMENTAL=0

cargo fmt --all --check
cargo clippy --workspace --all-targets -- -D warnings
# The API docs build without a broken link (dependencies' metadata comes from clippy's run).
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps
cargo build --workspace --bins
cargo test --workspace
