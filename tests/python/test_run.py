"""scraper_sim.run against the CLI's CSV, bit for bit."""

import pytest

import scraper_sim
from conftest import assert_frame_equals_csv, cli

CASES = [
    # The example: S8 with a supply drop at 12 s, 40 s, every 10th tick, noise on.
    dict(scenario="S8", faults=["U1@12s"], seed=1, duration_s=40, every=10, noise=True),
    # Two faults combined, every tick, noise off, another seed.
    dict(scenario="S4", faults=["U2@5s", "U6"], seed=7, duration_s=12, every=1, noise=False),
    # The paper's config (bundled) with an override, a fractional duration.
    dict(scenario="S5", faults=["U3@2.5s"], seed=3, duration_s=6.5, every=3, noise=True,
         config="joy-bls-paper", overrides={"material.mass_kg_per_m": 60.0}),
]


def cli_args(case, out):
    config = case.get("config")
    args = ["--config", f"configs/{config}.toml"] if config else []
    for k, v in case.get("overrides", {}).items():
        args += ["--set", f"{k}={v}"]
    faults = "+".join(case["faults"]) or "U0"
    args += ["batch", "--scenarios", case["scenario"], "--faults", faults,
             "--seeds", str(case["seed"]), "--duration", f"{case['duration_s']}s",
             "--every", str(case["every"]), "--noise", "on" if case["noise"] else "off",
             "--format", "csv", "--jobs", "1", "--out", str(out)]
    return args


@pytest.mark.parametrize("case", CASES, ids=["S8-U1", "S4-U2+U6", "S5-U3-paper"])
def test_run_matches_the_cli_csv_bit_for_bit(case, tmp_path):
    cli(*cli_args(case, tmp_path))
    (csv_file,) = tmp_path.glob("*.csv")
    df = scraper_sim.run(**case)
    assert len(df) > 0
    assert list(df.columns) == scraper_sim.COLUMNS
    assert_frame_equals_csv(df, csv_file)


def test_run_releases_the_gil_so_threads_run_side_by_side():
    # Two runs in two threads give the same frames as one after the other: nothing is shared.
    import threading

    frames = {}

    def go(seed):
        frames[seed] = scraper_sim.run(scenario="S1", seed=seed, duration_s=2, every=50)

    threads = [threading.Thread(target=go, args=(s,)) for s in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for seed in (1, 2):
        alone = scraper_sim.run(scenario="S1", seed=seed, duration_s=2, every=50)
        assert alone.equals(frames[seed])
    assert not frames[1]["v_n_meas_m_s"].equals(frames[2]["v_n_meas_m_s"])


def test_catalogues_carry_units_and_ranges():
    scenarios = scraper_sim.scenarios()
    assert [s["id"] for s in scenarios] == [f"S{i}" for i in range(1, 9)]
    assert scenarios[7]["off_s"] == 34.0 and scenarios[0]["off_s"] is None
    faults = {f["id"]: f for f in scraper_sim.faults()}
    assert faults["U1"]["magnitude_unit"] == "V line-to-line RMS drop"
    assert faults["U1"]["magnitude_range"] == (0.0, 500.0)
    keys = {i["key"]: i for i in scraper_sim.inputs()}
    assert keys["load"]["unit"] == "k_z" and keys["load_ramp_s"]["unit"] == "s"
    assert scraper_sim.Simulation.faults() == scraper_sim.faults()
    assert dict(scraper_sim.configs())["joy-bls"].startswith("#")
