#!/usr/bin/env bash
# The test command: set up, then run the default test suite (slow tests excluded).
# pytest's exit code is passed through; "no tests ran" (5) is a failure.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh || exit 1
.venv/bin/python -m pytest "$@"
rc=$?
if [ $rc -eq 5 ]; then echo "pytest collected no tests: failing" >&2; exit 1; fi
exit $rc
