#!/usr/bin/env bash
# Installs what is missing, builds build/hcp only (no tests), and runs the quickstart experiment.
#   scripts/run.sh [key=value ...]     e.g. scripts/run.sh runtime.seed=3
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec build/hcp run experiments/quickstart.yaml "$@"
