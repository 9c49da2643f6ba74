"""Shared helpers of the scraper_sim tests: the CLI built by cargo (target/release), run as a
real process, beside the installed wheel."""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "scraper-sim"
HMI = ROOT / "target" / "release" / "scraper-hmi"


def _need(binary):
    if not binary.exists():
        pytest.fail(f"{binary} is missing: run `cargo build --release --workspace` first")
    return str(binary)


def cli(*args, check=True):
    """Runs `scraper-sim ARGS` from the repository root; returns the finished process."""
    p = subprocess.run([_need(CLI), *args], cwd=ROOT, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"scraper-sim {' '.join(args)} failed ({p.returncode}): {p.stderr}")
    return p


def hmi(*args):
    return subprocess.run([_need(HMI), *args], cwd=ROOT, capture_output=True, text=True)


def cli_error(proc):
    """The one line after `error: ` of a CLI that refused its input (exit 2)."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [line for line in proc.stderr.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1, proc.stderr
    return lines[0][len("error: "):]


def read_csv_exact(path):
    """A CSV file's columns as text, header order."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return header, {name: [r[i] for r in body] for i, name in enumerate(header)}


def float_bits(values):
    """The IEEE-754 bits of floats (so -0.0 ≠ 0.0 and NaN compares too)."""
    return np.asarray(values, dtype=np.float64).view(np.int64)


def assert_frame_equals_csv(df, path):
    """Every cell of the DataFrame is the CSV's, bit for bit: floats parse back to the same bits
    (the CLI prints Rust's shortest round-trip form), ints and text are equal."""
    header, columns = read_csv_exact(path)
    assert list(df.columns) == header
    assert len(df) == len(columns[header[0]])
    for name in header:
        text = columns[name]
        got = df[name].to_numpy()
        if got.dtype == np.float64:
            want = float_bits([float(x) for x in text])
            assert np.array_equal(float_bits(got), want), name
        elif got.dtype == np.int64:
            assert got.tolist() == [int(x) for x in text], name
        else:
            assert list(got) == text, name


@pytest.fixture
def out_dir(tmp_path):
    return tmp_path


def unique(name):
    return f"{name}-{os.getpid()}"
