"""scraper_sim: the longwall scraper conveyor simulator in Python.

    import scraper_sim
    df = scraper_sim.run(scenario="S8", faults=["U1@12s"], seed=1, duration_s=40, every=10)

- ``run(...)``: one offline run as a pandas DataFrame, the columns and values ``scraper-sim
  batch`` writes for the same arguments.
- ``Simulation(config=None, overrides={}, seed=1)``: the model stepped from Python (a closed loop
  without the bus): ``.step(inputs, ticks=1)``, ``.outputs``, ``.snapshot()``, ``.restore()``.
- ``scenarios()``, ``faults()``, ``inputs()``: the catalogues, with units and ranges.
- ``scraper_sim.dask.batch(client, ...)``: a batch over a Dask cluster.

Every bad argument raises ``ValueError`` with the CLI's one-line message.
"""

import numpy as np
import pandas as pd

from . import _native
from ._native import Simulation, configs, faults, inputs, scenarios

__version__ = _native.__version__
COLUMNS = list(_native.COLUMNS)

__all__ = ["COLUMNS", "Simulation", "configs", "faults", "inputs", "run", "scenarios"]


def _frame(columns):
    """The native columns ({name: (dtype, data)}) as a DataFrame, numbers without a copy."""
    data = {}
    for name in COLUMNS:
        dtype, values = columns[name]
        data[name] = values if dtype == "str" else np.frombuffer(values, dtype=dtype)
    return pd.DataFrame(data, copy=False)


def run(scenario="S8", faults=(), seed=1, duration_s=40, every=10, noise=True, config=None,
        overrides=None):
    """One run of ``scenario`` with ``faults`` combined (CLI grammar: ``"U2"``, ``"U2@12.5s"``),
    transducer noise ``seed``, ``duration_s`` of sim time, every ``every``th 1 ms tick kept.

    ``config``: None (the bundled joy-bls set), ``"joy-bls-paper"``, or a TOML file's path;
    ``overrides``: ``{"section.key": value}`` as the CLI's ``--set``. Returns a DataFrame with the
    CSV's columns (``scraper_sim.COLUMNS``), bit for bit the values ``scraper-sim batch`` writes.
    The GIL is released while the model runs.
    """
    if isinstance(faults, str):
        faults = [faults]
    columns = _native.run(str(scenario), [str(f) for f in faults], seed, float(duration_s),
                          _integer("every", every), bool(noise), _config(config), overrides or {})
    return _frame(columns)


def _integer(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"--{name} {value!r}: expected an integer")
    return int(value)


def _config(config):
    return None if config is None else str(config)
