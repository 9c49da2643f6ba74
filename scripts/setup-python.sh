#!/usr/bin/env bash
# Makes .venv for the Python controller (examples/python/) with the official iceoryx2 package
# from PyPI, and pymodbus 3.x for the example PLC program (examples/plc/scan_loop.py). Idempotent: a .venv that exists is kept, and pip runs (and needs the network) only
# when `import iceoryx2` of the wanted version fails there.
#
#   scripts/setup-python.sh            # then: .venv/bin/python examples/python/controller.py --instance NAME
#
# PYTHON picks the interpreter that makes the venv (default python3, 3.9 or later).
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
VENV=.venv
WANT="0.10"
PYMODBUS="3"

if [[ ! -x "$VENV/bin/python" ]]; then
    echo "setup-python: creating $VENV with $("$PYTHON" --version 2>&1)" >&2
    if ! "$PYTHON" -m venv "$VENV"; then
        echo "setup-python: \`$PYTHON -m venv\` failed (on Debian/Ubuntu: apt-get install python3-venv)" >&2
        exit 1
    fi
fi

# Imported and of the wanted minor version: nothing to do (no network).
if "$VENV/bin/python" - "$WANT" "$PYMODBUS" <<'PY' 2>/dev/null; then
import sys
from importlib.metadata import version
import iceoryx2  # noqa: F401
import pymodbus  # noqa: F401
v = version("iceoryx2")
m = version("pymodbus")
ok = (v == sys.argv[1] or v.startswith(sys.argv[1] + ".")) and m.startswith(sys.argv[2] + ".")
sys.exit(0 if ok else 1)
PY
    exit 0
fi

echo "setup-python: installing iceoryx2==$WANT.* and pymodbus==$PYMODBUS.* into $VENV" >&2
"$VENV/bin/python" -m pip install --disable-pip-version-check --quiet "iceoryx2==$WANT.*" "pymodbus==$PYMODBUS.*"
"$VENV/bin/python" -c 'import iceoryx2; from importlib.metadata import version; print("setup-python: iceoryx2", version("iceoryx2"))' >&2
