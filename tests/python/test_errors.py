"""Bad input raises ValueError with the CLI's one-line message, never a crash."""

import math

import pytest

import scraper_sim
from conftest import cli, cli_error

BATCH = ["batch", "--duration", "1s", "--jobs", "1"]

RUN_CASES = [
    ("scenario", dict(scenario="S9"), ["--scenarios", "S9"]),
    ("fault", dict(faults=["U9"]), ["--faults", "U9"]),
    ("onset", dict(faults=["U2@soon"]), ["--faults", "U2@soon"]),
    ("seed", dict(seed=-1), ["--seeds=-1"]),
    ("duration", dict(duration_s=math.nan), ["--duration", "NaNs"]),
]

SET_CASES = [
    ("unknown field", {"chain.bogus": 1}, "chain.bogus=1"),
    ("unknown section", {"bogus.x": 1}, "bogus.x=1"),
    ("out of range", {"chain.nodes_per_tendon": -5}, "chain.nodes_per_tendon=-5"),
    ("wrong type", {"supply.line_voltage_v": "high"}, "supply.line_voltage_v=high"),
]


@pytest.mark.parametrize("name,kwargs,args", RUN_CASES, ids=[c[0] for c in RUN_CASES])
def test_run_bad_argument_has_the_cli_message(name, kwargs, args, tmp_path):
    batch = ["batch", "--jobs", "1"] if "--duration" in args else BATCH
    want = cli_error(cli(*batch, "--out", str(tmp_path), *args, check=False))
    with pytest.raises(ValueError) as e:
        scraper_sim.run(**{"duration_s": 1, **kwargs})
    assert str(e.value) == want


@pytest.mark.parametrize("name,overrides,arg", SET_CASES, ids=[c[0] for c in SET_CASES])
def test_bad_override_has_the_cli_message(name, overrides, arg, tmp_path):
    want = cli_error(cli("--set", arg, *BATCH, "--out", str(tmp_path), check=False))
    with pytest.raises(ValueError) as e:
        scraper_sim.run(duration_s=1, overrides=overrides)
    assert str(e.value) == want
    with pytest.raises(ValueError) as e:
        scraper_sim.Simulation(overrides=overrides)
    assert str(e.value) == want


def test_bad_config_file_has_the_cli_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[supply\n")
    want = cli_error(cli("--config", str(bad), *BATCH, "--out", str(tmp_path), check=False))
    with pytest.raises(ValueError) as e:
        scraper_sim.Simulation(config=str(bad))
    assert str(e.value) == want


def test_bad_fault_input_has_the_cli_message():
    # `scraper-sim run --fault X` checks its fault before it starts a node.
    want = cli_error(cli("run", "--fault", "U9", "--duration", "1s", check=False))
    with pytest.raises(ValueError) as e:
        scraper_sim.Simulation().step({"fault": "U9"})
    assert str(e.value) == want


def test_bad_load_input_has_the_hmi_message():
    from conftest import hmi

    want = cli_error(hmi("--instance", "scraper-sim-pytest-none", "load", "3"))
    sim = scraper_sim.Simulation()
    with pytest.raises(ValueError) as e:
        sim.step({"load": 3.0})
    assert str(e.value) == want
    with pytest.raises(ValueError, match=r"^load NaN: k_z must be finite"):
        sim.step({"load": math.nan})


@pytest.mark.parametrize("inputs,match", [
    ({"bogus": 1}, r"^inputs: unknown key `bogus`: expected one of control, "),
    ({"contactors": [True]}, r"^contactors \[True\]: expected 3 booleans"),
    ({"control": "auto"}, r"^control auto: expected local or remote$"),
    ({"clear_fault": "U9"}, r"^unknown fault `U9`: expected U0 or one of U1, "),
    ({"load_ramp_s": 1.0}, r"^load_ramp_s: only with load$"),
    ({"start": "yes"}, r"^start yes: expected True or False$"),
])
def test_bad_inputs_raise_one_line_value_errors(inputs, match):
    sim = scraper_sim.Simulation()
    with pytest.raises(ValueError, match=match):
        sim.step(inputs)
    assert sim.tick == 0, "a refused input steps nothing"
    sim.step()
    assert sim.tick == 1


def test_other_bad_values():
    with pytest.raises(ValueError, match=r"^seed -1: expected an integer"):
        scraper_sim.Simulation(seed=-1)
    with pytest.raises(ValueError, match=r"^ticks 0: expected an integer ≥ 1$"):
        scraper_sim.Simulation().step(ticks=0)
    with pytest.raises(ValueError, match=r"^--every 0: "):
        scraper_sim.run(duration_s=1, every=0)
    with pytest.raises(ValueError):
        scraper_sim.Simulation().restore(b"not a snapshot")
