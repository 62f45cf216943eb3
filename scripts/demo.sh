#!/usr/bin/env bash
# The main job on a fresh machine: installs what it needs and runs the demo on built-in defaults.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$ROOT"
teleweld demo "$@"
