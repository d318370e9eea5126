#!/usr/bin/env bash
# The main job: set up, then render the default scene suite into reports/latest/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m compare report "$@"
