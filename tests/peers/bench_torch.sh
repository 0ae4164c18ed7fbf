#!/usr/bin/env bash
# The ensemble against PyTorch (CPU), inference and training, in one run:
#   tests/peers/bench_torch.sh
# Makes the bench-only venv target/peer-venv-torch (torch from PyPI, about 6 GB with its CUDA
# libraries; never the test venv) on its first run, then runs the bench. $ASV_TORCH_PYTHON picks
# another Python with torch instead.
set -euo pipefail
cd "$(dirname "$0")/../.."
if [[ -z "${ASV_TORCH_PYTHON:-}" ]]; then
    venv=target/peer-venv-torch
    if ! "$venv/bin/python" -c "import torch" 2>/dev/null; then
        echo "making the bench-only venv $venv (torch from PyPI, about 6 GB)" >&2
        python3 -m venv "$venv"
        "$venv/bin/pip" install --quiet --progress-bar on -r tests/peers/requirements-torch.txt
    fi
    export ASV_TORCH_PYTHON="$PWD/$venv/bin/python"
fi
exec cargo bench -p field_estimator --bench ensemble_vs_torch
