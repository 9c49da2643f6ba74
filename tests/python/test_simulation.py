"""The closed-loop Simulation: a controller in Python drives the switchgear inputs."""

import numpy as np

import scraper_sim
from conftest import cli, read_csv_exact

TICKS_PER_S = 1000
QUIET = {"transducers.noise_enabled": False}


def cli_s1(tmp_path, every):
    """The CLI's S1 (idle run-up, all drives at 1 s), healthy, noise off, 40 s."""
    cli("batch", "--scenarios", "S1", "--faults", "U0", "--seeds", "1", "--duration", "40s",
        "--every", str(every), "--noise", "off", "--format", "csv", "--jobs", "1",
        "--out", str(tmp_path))
    return read_csv_exact(tmp_path / "S1_U0_seed1.csv")[1]


def test_all_drives_at_once_in_remote_is_s1_bit_for_bit(tmp_path):
    # Remote control closing every drive at 1 s is what the sequencer does in S1: the same ticks.
    want = cli_s1(tmp_path, every=1000)
    sim = scraper_sim.Simulation(overrides=QUIET, seed=1)
    assert sim.step({"control": "remote", "load": 0.0}, ticks=TICKS_PER_S) == ["accepted"] * 2
    on = [True] * 3
    assert sim.step({"control_voltage": on, "contactors": on}) == ["accepted"]
    got = {name: [] for name in ("t_s", "v_n_m_s", "i0_a", "m_gn_nm", "run_state")}
    for second in range(2, 41):
        sim.step(ticks=TICKS_PER_S if second > 2 else TICKS_PER_S - 1)
        o = sim.outputs
        for name in got:
            got[name].append(o[name])
    for name in ("t_s", "v_n_m_s", "i0_a", "m_gn_nm"):
        wanted = np.array([float(x) for x in want[name][1:]])
        assert np.array_equal(np.array(got[name]).view(np.int64), wanted.view(np.int64)), name
    assert got["run_state"][-1] == "Running" == want["run_state"][-1]


def test_a_python_start_sequencer_reaches_the_cli_steady_state(tmp_path):
    """Auxiliary drive first, the mains once its current has fallen below 2·I_n and 0.5 s have
    passed (the reference controller's sequence), then the steady state of the CLI's S1."""
    want = cli_s1(tmp_path, every=100)
    sim = scraper_sim.Simulation(overrides=QUIET, seed=1)
    sim.step({"control": "remote"}, ticks=TICKS_PER_S)
    assert sim.outputs["run_state"] == "Stopped"
    sim.step({"control_voltage": [False, False, True], "contactors": [False, False, True]})
    aux_since = sim.time_s
    rated_a = 268.0
    while not (sim.outputs["i2_meas_a"] < 2 * rated_a and sim.time_s - aux_since >= 0.5):
        sim.step()
        assert sim.time_s < 11, "the auxiliary drive did not run up"
    assert sim.outputs["contactor2"] == 1 and sim.outputs["contactor0"] == 0
    sim.step({"control_voltage": [True] * 3, "contactors": [True] * 3})
    sim.step(ticks=round((40 - sim.time_s) * TICKS_PER_S))
    o = sim.outputs
    assert o["run_state"] == "Running" and o["t_s"] == 40.0
    assert [o[f"contactor{d}"] for d in range(3)] == [1, 1, 1]
    for name in ("v_n_m_s", "m_gn_nm", "m_gp_nm", "i0_a", "i1_a", "i2_a"):
        cli_final = float(want[name][-1])
        assert abs(o[name] - cli_final) <= 0.01 * abs(cli_final), (name, o[name], cli_final)


def test_snapshot_and_restore_continue_bit_for_bit():
    sim = scraper_sim.Simulation(seed=5)
    sim.step({"start": True, "load": 0.6, "load_ramp_s": 2.0}, ticks=1500)
    saved = sim.snapshot()
    sim.step({"fault": "U2"}, ticks=700)
    first = sim.outputs
    sim.restore(saved)
    assert sim.tick == 1500
    sim.step({"fault": "U2"}, ticks=700)
    assert sim.outputs == first
    assert first["faults_active"] == "U2"


def test_refusals_are_verdicts_not_errors():
    sim = scraper_sim.Simulation()
    # Controller frames count only in remote control; an e-stop latches until a reset.
    assert sim.step({"contactors": [True] * 3}) == [
        "refused: controller commands are ignored in local control"]
    assert sim.step({"estop": True, "start": True}) == [
        "accepted", "refused: e-stop latched, send reset first"]
    assert sim.outputs["estop_latched"] is True
