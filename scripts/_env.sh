# Sourced by the other scripts: makes sure .venv exists and holds the project with
# the extras the scripts need; reinstalls when pyproject.toml changes.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
EXTRAS="${TELEWELD_EXTRAS:-gui,test,holtwinters,tracking}"
stamp="$(sha256sum "$ROOT/pyproject.toml" | cut -c1-16)-$EXTRAS"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$VENV/.teleweld-stamp" 2>/dev/null)" != "$stamp" ]; then
    echo "setting up $VENV (extras: $EXTRAS)" >&2
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip >&2 2>/dev/null || true
    # pip's log goes to a file (this machine's index configuration makes it chatty) and is
    # shown only when the install fails.
    if ! "$VENV/bin/python" -m pip install --quiet -e "$ROOT[$EXTRAS]" >"$VENV/pip.log" 2>&1; then
        cat "$VENV/pip.log" >&2
        echo "error: installing the project into $VENV failed (log above)" >&2
        exit 1
    fi
    echo "$stamp" > "$VENV/.teleweld-stamp"
fi
export PATH="$VENV/bin:$PATH"
export MPLBACKEND=Agg
