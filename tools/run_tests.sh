#!/usr/bin/env bash
# make test: the whole suite inside the project's environment.
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source ros2_ws/env.sh
exec python -m pytest "$@"
