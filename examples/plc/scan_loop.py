#!/usr/bin/env python3
"""An example PLC program for the Modbus TCP gateway, written as a PLC scan loop.

Every 10 ms: read the inputs (input registers and discrete inputs), run the logic, write the
outputs (the six output coils and the heartbeat register). The logic is the start sequence of
``scraper-ctl``: on the operator's start, close the auxiliary drive (2) first, then the main
drives (0, 1) once the auxiliary drive's measured current is below 2·I_n and at least 0.5 s have
passed; stop on the operator's stop; open everything on a trip or an e-stop; and load
supervision on the measured currents (report "cut the load" after 2 s above I_pn, open
everything when a thermal image reaches 90 % of the relay's trip level).

    scraper-sim run --instance rig --control remote &
    scraper-sim gateway modbus --instance rig &
    .venv/bin/python examples/plc/scan_loop.py --port 5020 --json    # then: scraper-hmi --instance rig start

Timers run on the node's sim time (tick × 1 ms), read from the ``tick`` register. Addresses are
the gateway's register map (``scraper-sim gateway modbus --print-map``; docs/modbus.md);
``--print-addresses`` prints the ones used here, and a test checks them against the map.

A scan that starts more than 50 ms late is reported on stderr (a PLC stalled for longer than the
node's watchdog, 100 ms by default, trips the drives).

Exit codes: 0 after SIGINT/SIGTERM (everything opened first), 2 bad usage, 1 the gateway is
unreachable or gone.
"""

import argparse
import json
import signal
import sys
import time

# The register map (zero-based addresses), as a PLC program would declare it.
ADDR = {
    # input registers
    "tick": 0,
    "run_state": 2,
    "control_mode": 3,
    "operator_command": 4,
    "trip0": 7,
    "i0_meas_a": 19,
    "i1_meas_a": 20,
    "i2_meas_a": 21,
    "v_n_meas_m_s": 16,
    # discrete inputs
    "estop_latched": 6,
    # coils
    "control_voltage0": 0,
    "contactor0": 3,
    # holding registers
    "heartbeat": 0,
}
IR_READ = (0, 32)  # start, count: state words and every int16 channel
DI_READ = (0, 22)
CURRENT_SCALE_A = 0.1
SPEED_SCALE_M_S = 0.001

RUN_RUNNING, RUN_TRIPPED, RUN_ESTOP = 2, 4, 5
OPERATOR_START, OPERATOR_STOP = 1, 2
AUX_DRIVE = 2
IDLE, AUX_ONLY, ALL_ON = "idle", "aux_only", "all_on"


class Settings:
    """The defaults match configs/joy-bls.toml (as scraper-ctl's)."""

    def __init__(self, rated_current_a=268.0, overload_pickup_a=321.6, thermal_tau_s=284.0):
        self.rated_current_a = rated_current_a
        self.aux_release_ratio = 2.0
        self.main_delay_ns = 500_000_000
        self.start_timeout_ns = 10_000_000_000
        self.overload_pickup_a = overload_pickup_a
        self.cut_load_after_ns = 2_000_000_000
        self.thermal_tau_s = thermal_tau_s
        self.thermal_stop_fraction = 0.9


class Logic:
    """The PLC program's logic: inputs in, outputs out, no I/O."""

    def __init__(self, settings, out):
        self.s = settings
        self.out = out
        self.phase = IDLE
        self.aux_since_ns = 0
        self.operator_level = None
        self.theta_a2 = [0.0, 0.0, 0.0]
        self.last_ns = None
        self.above_since_ns = None
        self.cut_load = False
        self.start_armed = False
        self.refused = False

    def outputs(self):
        """Per drive: closed (control voltage on and contactor closed)."""
        return {ALL_ON: [True] * 3, AUX_ONLY: [False, False, True]}.get(self.phase, [False] * 3)

    def scan(self, tick, sim_ns, run_state, operator_command, trips, estop, currents_a):
        s = self.s
        dt_s = 0.0 if self.last_ns is None else max(sim_ns - self.last_ns, 0) * 1e-9
        self.last_ns = sim_ns
        for d, i in enumerate(currents_a):
            self.theta_a2[d] += dt_s * (i * i - self.theta_a2[d]) / s.thermal_tau_s
        latched = run_state in (RUN_TRIPPED, RUN_ESTOP) or estop or any(trips)
        if latched and self.phase != IDLE:
            self.open_all(tick, "latched")
        # The operator's command is a level: its edge to "start" arms a start, which is carried
        # out once nothing is latched (a reset may still be on its way); "stop" opens everything.
        if operator_command != self.operator_level:
            self.operator_level = operator_command
            self.start_armed = operator_command == OPERATOR_START
            if operator_command == OPERATOR_STOP and self.phase != IDLE:
                self.open_all(tick, "operator")
        if self.start_armed and self.phase == IDLE:
            if latched:
                if not self.refused:
                    self.refused = True
                    self.out({"tick": tick, "action": "start_waiting", "reason": "a trip or e-stop is latched"})
            else:
                self.start_armed, self.refused = False, False
                self.phase, self.aux_since_ns = AUX_ONLY, sim_ns
                self.out({"tick": tick, "action": "close_aux"})
        elif self.phase != IDLE:
            self.start_armed = False
        if self.phase == AUX_ONLY:
            elapsed = sim_ns - self.aux_since_ns
            aux = currents_a[AUX_DRIVE]
            if elapsed >= s.main_delay_ns and aux < s.aux_release_ratio * s.rated_current_a:
                self.phase = ALL_ON
                self.out({"tick": tick, "action": "close_mains", "aux_current_a": aux})
            elif elapsed >= s.start_timeout_ns:
                self.open_all(tick, "start_timeout")
        # Load supervision on the measured currents.
        pickup_a2 = s.overload_pickup_a ** 2
        hot = max(range(3), key=lambda d: self.theta_a2[d])
        if self.phase != IDLE and self.theta_a2[hot] >= s.thermal_stop_fraction * pickup_a2:
            self.open_all(tick, "thermal", drive=hot, thermal_fraction=self.theta_a2[hot] / pickup_a2)
        above = self.phase == ALL_ON and run_state == RUN_RUNNING and any(i > s.overload_pickup_a for i in currents_a)
        if above:
            if self.above_since_ns is None:
                self.above_since_ns = sim_ns
            if sim_ns - self.above_since_ns > s.cut_load_after_ns and not self.cut_load:
                self.cut_load = True
                self.out({"tick": tick, "action": "request", "meaning": "cut the load"})
        else:
            self.above_since_ns = None
            if self.cut_load:
                self.cut_load = False
                self.out({"tick": tick, "action": "request", "meaning": "none"})

    def open_all(self, tick, cause, **detail):
        self.phase = IDLE
        self.out({"tick": tick, "action": "open_all", "cause": cause, **detail})


def main(argv=None):
    p = argparse.ArgumentParser(description="Example PLC scan loop for the scraper-sim Modbus gateway.")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=5020)
    p.add_argument("--unit-id", type=int, default=1)
    p.add_argument("--scan-ms", type=float, default=10.0, help="scan period (default 10 ms)")
    p.add_argument("--tick-ms", type=float, default=1.0, help="the node's control tick")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.add_argument("--print-addresses", action="store_true", help="print the addresses used, as JSON, and exit")
    args = p.parse_args(argv)
    if args.print_addresses:
        print(json.dumps(ADDR))
        return 0
    if args.scan_ms <= 0 or args.tick_ms <= 0:
        print("error: --scan-ms and --tick-ms must be above 0", file=sys.stderr)
        return 2

    def out(n):
        print(json.dumps(n) if args.json else " ".join(f"{k}={v}" for k, v in n.items()), flush=True)

    from pymodbus.client import ModbusTcpClient

    client = ModbusTcpClient(args.host, port=args.port, timeout=1, retries=0)
    if not client.connect():
        print(f"error: no Modbus gateway at {args.host}:{args.port}", file=sys.stderr)
        return 1
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    logic = Logic(Settings(), out)
    unit = args.unit_id
    heartbeat = 0
    period = args.scan_ms / 1000.0
    next_scan = time.monotonic()
    out({"event": "connected", "host": args.host, "port": args.port})
    try:
        while not stop:
            # 1. Read the inputs.
            ir = client.read_input_registers(IR_READ[0], count=IR_READ[1], device_id=unit)
            di = client.read_discrete_inputs(DI_READ[0], count=DI_READ[1], device_id=unit)
            if ir.isError() or di.isError():
                print(f"error: read refused: {ir} {di}", file=sys.stderr)
                return 1
            r, bits = ir.registers, di.bits
            tick = (r[ADDR["tick"]] << 16) | r[ADDR["tick"] + 1]
            signed = lambda w: w - 65536 if w >= 32768 else w  # noqa: E731
            currents = [signed(r[ADDR[f"i{d}_meas_a"]]) * CURRENT_SCALE_A for d in range(3)]
            trips = [r[ADDR["trip0"] + d] for d in range(3)]
            # 2. The logic.
            logic.scan(
                tick,
                int((tick + 1) * args.tick_ms * 1e6),
                r[ADDR["run_state"]],
                r[ADDR["operator_command"]],
                trips,
                bits[ADDR["estop_latched"]],
                currents,
            )
            # 3. Write the outputs: control voltages and contactors, then the heartbeat.
            closed = logic.outputs()
            w = client.write_coils(ADDR["control_voltage0"], closed + closed, device_id=unit)
            heartbeat = (heartbeat + 1) & 0xFFFF
            h = client.write_register(ADDR["heartbeat"], heartbeat, device_id=unit)
            if w.isError() or h.isError():
                print(f"error: write refused: {w} {h}", file=sys.stderr)
                return 1
            took = time.monotonic() - (next_scan)
            if took > 0.05:
                print(f"late scan: {took * 1000:.1f} ms behind at tick {tick}", file=sys.stderr, flush=True)
            next_scan += period
            time.sleep(max(0.0, next_scan - time.monotonic()))
            if next_scan < time.monotonic() - period:
                next_scan = time.monotonic()
    except Exception as e:  # the gateway went away mid-scan
        if stop:
            return 0
        print(f"error: {e}", file=sys.stderr)
        return 1
    # Leave cleanly: open everything (the chain runs down), then stop feeding the watchdog.
    client.write_coils(ADDR["control_voltage0"], [False] * 6, device_id=unit)
    client.write_register(ADDR["heartbeat"], (heartbeat + 1) & 0xFFFF, device_id=unit)
    client.close()
    out({"event": "stopped"})
    return 0


if __name__ == "__main__":
    sys.exit(main())
