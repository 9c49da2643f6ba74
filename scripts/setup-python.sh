#!/usr/bin/env bash
# Makes .venv for the Python controller (examples/python/) with the official iceoryx2 package
# from PyPI, pymodbus 3.x for the example PLC program (examples/plc/scan_loop.py), asyncua 2.x
# for the OPC UA gateway tests (tests/opcua_client.py), and numpy 2, pandas 3 and pyarrow 26 for
# the benchmark (the Parquet test, the PCA baseline, the detector). Idempotent: a .venv that
# exists is kept, and pip runs (and needs the network) only when an import of the wanted versions
# fails there. Then the scraper_sim wheel (python/), rebuilt only when its sources changed.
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
ASYNCUA="2"
# The benchmark's data stack: numpy, pandas, pyarrow (major versions).
DATA_PKGS=("numpy==2.*" "pandas==3.*" "pyarrow==26.*")
# The independent MCAP reader of the export tests (tests/mcap_read.py); it brings zstandard.
MCAP_PKGS=("mcap==1.*")
# The live view's tests (tests/foxglove_client.py): a foxglove.websocket.v1 client on websockets.
FOXGLOVE_PKGS=("websockets>=13,<18")

if [[ ! -x "$VENV/bin/python" ]]; then
    echo "setup-python: creating $VENV with $("$PYTHON" --version 2>&1)" >&2
    if ! "$PYTHON" -m venv "$VENV"; then
        echo "setup-python: \`$PYTHON -m venv\` failed (on Debian/Ubuntu: apt-get install python3-venv)" >&2
        exit 1
    fi
fi

# Imported and of the wanted minor version: nothing to do (no network).
if "$VENV/bin/python" - "$WANT" "$PYMODBUS" "$ASYNCUA" <<'PY' 2>/dev/null; then
import sys
from importlib.metadata import version
import iceoryx2  # noqa: F401
import pymodbus  # noqa: F401
import asyncua  # noqa: F401
import numpy, pandas, pyarrow  # noqa: F401,E401
import mcap.reader  # noqa: F401
import zstandard  # noqa: F401
import websockets.sync.client  # noqa: F401
ok_data = (version("numpy").startswith("2.") and version("pandas").startswith("3.")
           and version("pyarrow").startswith("26."))
v = version("iceoryx2")
m = version("pymodbus")
a = version("asyncua")
ok = (v == sys.argv[1] or v.startswith(sys.argv[1] + ".")) and m.startswith(sys.argv[2] + ".") and a.startswith(sys.argv[3] + ".")
ok_mcap = version("mcap").startswith("1.")
sys.exit(0 if ok and ok_data and ok_mcap else 1)
PY
    :
else
echo "setup-python: installing iceoryx2==$WANT.*, pymodbus==$PYMODBUS.*, asyncua==$ASYNCUA.* and ${DATA_PKGS[*]} ${MCAP_PKGS[*]} ${FOXGLOVE_PKGS[*]} into $VENV" >&2
"$VENV/bin/python" -m pip install --disable-pip-version-check --quiet "iceoryx2==$WANT.*" "pymodbus==$PYMODBUS.*" "asyncua==$ASYNCUA.*" "${DATA_PKGS[@]}" "${MCAP_PKGS[@]}" "${FOXGLOVE_PKGS[@]}"
"$VENV/bin/python" -c 'import iceoryx2; from importlib.metadata import version; print("setup-python: iceoryx2", version("iceoryx2"))' >&2
fi

# The Python package scraper_sim (python/): maturin builds its wheel (scripts/build-wheel.sh),
# pytest runs its tests (tests/python/), dask + distributed run its batches on a cluster.
# Checked on their own; pip runs only when one is missing or of another version.
WHEEL_PKGS=("maturin==1.16.*" "pytest==8.*" "dask==2026.*" "distributed==2026.*")
if ! "$VENV/bin/python" - <<'PY' 2>/dev/null; then
import sys
from importlib.metadata import version
import dask, distributed, pytest  # noqa: F401,E401
ok = (version("maturin").startswith("1.16.") and version("pytest").startswith("8.")
      and version("dask").startswith("2026.") and version("distributed").startswith("2026."))
sys.exit(0 if ok else 1)
PY
    echo "setup-python: installing ${WHEEL_PKGS[*]} into $VENV" >&2
    "$VENV/bin/python" -m pip install --disable-pip-version-check --quiet "${WHEEL_PKGS[@]}"
fi
# The wheel itself: built and installed again only when its sources changed since the last time
# (the stamp is a hash of them), so a second run costs a hash and an import.
stamp="$(scripts/build-wheel.sh --stamp)"
if [[ "$(cat "$VENV/.scraper_sim.stamp" 2>/dev/null)" != "$stamp" ]] \
    || ! "$VENV/bin/python" -c 'import scraper_sim' 2>/dev/null; then
    echo "setup-python: building and installing the scraper_sim wheel" >&2
    wheel="$(scripts/build-wheel.sh)"
    "$VENV/bin/python" -m pip install --disable-pip-version-check --quiet --no-deps --force-reinstall "$wheel"
    echo "$stamp" >"$VENV/.scraper_sim.stamp"
fi
