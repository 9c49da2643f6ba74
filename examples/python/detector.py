"""An example fault detector for scraper-sim, on the official iceoryx2 binding.

    scripts/setup-python.sh                      # once: makes .venv with iceoryx2 0.10
    scraper-sim run --instance rig --record run.rec &
    .venv/bin/python examples/python/detector.py --instance rig [--thresholds FILE]
    scraper-sim soak --detector '.venv/bin/python examples/python/detector.py --instance rig'

It reads every sample on ``scraper/<instance>/samples`` and publishes one verdict per sample on
``scraper/<instance>/alarms`` (``wire.Alarm``: the sample's tick, alarm 0/1, diagnosed fault 0,
score): a per-channel threshold detector. A sample alarms when any watched channel is outside its
band, from ``after_s`` of simulated time on (the run-up is not the operating point the bands
describe). The score is the largest excess over a band, in units of the band's half-width
(≤ 0 inside every band).

Bands: a JSON file ``{"after_s": 5.0, "bands": {"i0_a": [lo, hi], ...}}`` (channels are
``wire.Sample`` fields), or built in: every motor current within 0 … 321.6 A (the overload relay's
pickup of configs/joy-bls.toml) after 5 s. Exit codes: 0 after SIGINT/SIGTERM or when the node is
gone (with ``--until-gone``), 2 bad usage or a bad thresholds file, 3 no simulator on that instance.
"""

import argparse
import json
import math
import signal
import sys
import time

import iceoryx2 as iox2

import wire
from controller import NoNode, iox_config, node_alive

SAMPLE_BUFFER = 8192
NODE_CHECK_S = 0.5
BUILT_IN = {"after_s": 5.0, "bands": {"i0_a": [0.0, 321.6], "i1_a": [0.0, 321.6], "i2_a": [0.0, 321.6]}}
CHANNELS = [f[0] for f in wire.Sample._fields_ if f[1] is wire.ctypes.c_double]


class BadThresholds(Exception):
    """The thresholds file is unusable (exit 2)."""


def load_thresholds(path):
    """``(after_s, [(channel, lo, hi)])`` from ``path``, or the built-in bands when ``None``."""
    if path is None:
        spec = BUILT_IN
    else:
        try:
            with open(path, encoding="utf-8") as f:
                spec = json.load(f)
        except (OSError, ValueError) as e:
            raise BadThresholds(f"{path}: {e}") from None
    after_s = spec.get("after_s", 0.0)
    bands = spec.get("bands")
    if not isinstance(after_s, (int, float)) or not math.isfinite(after_s) or after_s < 0:
        raise BadThresholds(f"{path}: `after_s` must be a number ≥ 0")
    if not isinstance(bands, dict) or not bands:
        raise BadThresholds(f"{path}: `bands` must map channels to [lo, hi]")
    out = []
    for ch, band in bands.items():
        ok = isinstance(band, list) and len(band) == 2 and all(isinstance(v, (int, float)) for v in band)
        if ch not in CHANNELS or not ok or not (math.isfinite(band[0]) and math.isfinite(band[1])) or band[0] >= band[1]:
            raise BadThresholds(f"{path}: band `{ch}`: want one of {CHANNELS} with [lo, hi], lo < hi")
        out.append((ch, float(band[0]), float(band[1])))
    return float(after_s), out


def judge(sample, after_s, bands):
    """``(alarm, score)`` of one sample: the largest excess over a band in half-widths."""
    score = -math.inf
    for ch, lo, hi in bands:
        v = getattr(sample, ch)
        half = (hi - lo) / 2.0
        score = max(score, (abs(v - (lo + hi) / 2.0) - half) / half)
    armed = sample.sim_time_ns * 1e-9 >= after_s
    return (1 if armed and score > 0.0 else 0), score


class Ports:
    """The detector's ports: the samples it reads and the alarms it publishes."""

    def __init__(self, instance, cfg):
        if not node_alive(cfg, instance):
            raise NoNode(instance)
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new("scraper-detector-py"))
            .config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        verifier = iox2.AttributeVerifier.new().require(
            iox2.AttributeKey.new(wire.WIRE_VERSION_KEY), iox2.AttributeValue.new(str(wire.WIRE_VERSION))
        )
        self.samples_svc = self.open(instance, wire.SAMPLES, wire.Sample, verifier)
        # The alarms service exists once a recording node or a subscriber (soak, hmi) made it.
        self.alarms_svc = self.open(instance, wire.ALARMS, wire.Alarm, verifier)
        self.samples = self.samples_svc.subscriber_builder().buffer_size(SAMPLE_BUFFER).create()
        self.alarms = self.alarms_svc.publisher_builder().max_loaned_samples(2).create()

    def open(self, instance, leaf, payload, verifier):
        name = iox2.ServiceName.new(wire.service_name(instance, leaf))
        try:
            return self.node.service_builder(name).publish_subscribe(payload).open_with_attributes(verifier)
        except iox2.PublishSubscribeOpenError:
            raise NoNode(instance) from None


def main(argv=None):
    p = argparse.ArgumentParser(description="Example per-channel threshold detector for scraper-sim.")
    p.add_argument("--instance", default="default", help="instance name of the node (scraper/<instance>/…)")
    p.add_argument("--thresholds", help="JSON bands {after_s, bands: {channel: [lo, hi]}} (default: built in)")
    p.add_argument("--wait-node", type=float, default=10.0, help="seconds to wait for the node and its services")
    args = p.parse_args(argv)
    try:
        after_s, bands = load_thresholds(args.thresholds)
    except BadThresholds as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    cfg = iox_config()
    t0 = time.monotonic()
    while True:
        try:
            ports = Ports(args.instance, cfg)
            break
        except NoNode:
            if time.monotonic() - t0 >= args.wait_node or stop:
                print(f"error: no simulator on instance `{args.instance}`", file=sys.stderr)
                return 3
            time.sleep(0.05)
    judged = alarms = 0
    last_check = time.monotonic()
    gone = False
    while not stop:
        s = ports.samples.receive()
        if s is None:
            now = time.monotonic()
            if now - last_check >= NODE_CHECK_S:
                last_check = now
                if not node_alive(cfg, args.instance):
                    gone = True
                    break
            time.sleep(0.0005)
            continue
        sample = wire.Sample.from_buffer_copy(s.payload().contents)
        s.delete()
        alarm, score = judge(sample, after_s, bands)
        v = wire.Alarm(tick=sample.tick, score=score, wall_time_ns=time.monotonic_ns(), alarm=alarm, fault_code=0)
        ports.alarms.send_copy(v)
        judged += 1
        alarms += alarm
    print(f"detector.py `{args.instance}`: {judged} samples judged, {alarms} alarms; "
          + ("the node is gone" if gone else "stopped by signal"), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
