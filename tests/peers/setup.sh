#!/usr/bin/env bash
# Create (or update) the Python venv used by the peer tests and install requirements.txt.
# Usage: tests/peers/setup.sh        (venv at $BACKSEAT_PEERS_VENV or /var/tmp/backseat-peers-venv)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="${BACKSEAT_PEERS_VENV:-/var/tmp/backseat-peers-venv}"
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
stamp="$venv/.requirements.sha"
want="$(sha256sum "$here/requirements.txt" | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null || true)" != "$want" ]; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
  echo "$want" > "$stamp"
fi
echo "$venv/bin/python"
