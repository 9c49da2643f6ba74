"""A Python controller for scraper-sim in remote control, on the official iceoryx2 binding.

    scripts/setup-python.sh                      # once: makes .venv with iceoryx2 0.10
    scraper-sim run --instance rig --control remote &
    .venv/bin/python examples/python/controller.py --instance rig
    scraper-hmi --instance rig start             # the operator's start, a request to us

It does what the Rust reference controller (``scraper-ctl``, bus/src/controller/) does:

- a start sequencer: on the operator's start, close the auxiliary drive (2) first, the main drives
  (0, 1) once its measured current has fallen below 2·I_n and 0.5 s have passed, whichever is
  later (abandoned after 10 s);
- stop: on the operator's stop, open everything;
- a load supervisor on the measured currents: raise the operator request 1 "cut the load" when a
  drive stays above I_pn for more than 2 s; keep a thermal image θ like the relay's,
  dθ/dt = (I² − θ)/τ, and open everything at 90 % of I_pn², before the relay trips (request 2);
- after an e-stop or a trip it opens everything and waits for the next start.

Every sample k is answered with the command for tick k + 1 and a heartbeat that increases by one.
Exit codes: 0 after SIGINT/SIGTERM (everything opened first), 2 bad usage, 3 no simulator on
that instance, 1 anything else.
"""

import argparse
import collections
import json
import os
import re
import signal
import sys
import time

import iceoryx2 as iox2

import presence
import wire

AUX_DRIVE = 2  # the tail sprocket's; drives 0 and 1 are the main drives at the head

REQUEST_NONE = 0
REQUEST_CUT_LOAD = 1
REQUEST_THERMAL_STOP = 2
REQUEST_START_FAILED = 3
REQUEST_NAMES = {
    REQUEST_NONE: "none",
    REQUEST_CUT_LOAD: "cut the load",
    REQUEST_THERMAL_STOP: "stopped on the thermal image, cooling",
    REQUEST_START_FAILED: "start failed: the auxiliary drive did not run up",
}

SAMPLE_BUFFER = 256
STATUS_BUFFER = 256
EVENT_BUFFER = 256
NODE_CHECK_S = 1.0

IDLE, AUX_ONLY, ALL_ON = "idle", "aux_only", "all_on"


class NoNode(Exception):
    """No simulator serves the instance (exit 3)."""


class Settings:
    """The controller's settings; the defaults match configs/joy-bls.toml."""

    def __init__(self, rated_current_a=268.0, overload_pickup_a=321.6, thermal_tau_s=284.0):
        self.rated_current_a = rated_current_a
        self.aux_release_ratio = 2.0
        self.main_delay_ns = 500_000_000
        self.start_timeout_ns = 10_000_000_000
        self.overload_pickup_a = overload_pickup_a
        self.cut_load_after_ns = 2_000_000_000
        self.thermal_tau_s = thermal_tau_s
        self.thermal_stop_fraction = 0.9
        self.thermal_restart_fraction = 0.8


class Logic:
    """The decisions, with no I/O and no clock: timers run on sim time (Sample.sim_time_ns), so a
    lockstep run decides the same at the same tick every time. ``out(kind, **detail)`` is told
    what was done."""

    def __init__(self, settings, out):
        self.s = settings
        self.out = out
        self.phase = IDLE
        self.aux_since_ns = 0
        self.request = REQUEST_NONE
        self.theta_a2 = [0.0] * wire.DRIVES
        self.above_since_ns = None
        self.below_since_ns = None
        self.seen_status = False
        self.remote = False
        self.latched = False
        self.running = False
        self.operator_level = 0
        self.tick_ns = 1_000_000
        self.pending = None
        self.last_sim_ns = None

    def pickup_a2(self):
        return self.s.overload_pickup_a ** 2

    def closed(self):
        """Per drive: 1 closed (control voltage on, contactor closed), 0 open."""
        if self.phase == ALL_ON:
            return [1, 1, 1]
        if self.phase == AUX_ONLY:
            return [0, 0, 1]
        return [0, 0, 0]

    def on_status(self, st):
        remote = st.control_mode == wire.CONTROL_REMOTE
        first = not self.seen_status
        self.seen_status = True
        self.tick_ns = max(st.tick_ns, 1)
        self.latched = (
            st.run_state in (wire.RUN_TRIPPED, wire.RUN_ESTOP)
            or st.estop == 1
            or any(d.trip_code != 0 for d in st.drives)
        )
        self.running = st.run_state == wire.RUN_RUNNING
        if first:
            self.theta_a2 = [max(d.thermal_fraction, 0.0) * self.pickup_a2() for d in st.drives]
        if remote and (first or not self.remote):
            def closed(d):
                return st.drives[d].contactor == 1 and st.drives[d].control_voltage == 1

            if not self.latched and all(closed(d) for d in range(wire.DRIVES)):
                self.phase = ALL_ON
            elif not self.latched and closed(AUX_DRIVE):
                self.phase, self.aux_since_ns = AUX_ONLY, st.sim_time_ns
            else:
                self.phase = IDLE
            self.out("took_over", phase=self.phase)
        if not remote and self.remote and self.phase != IDLE:
            self.phase = IDLE
            self.out("open_all", cause="local")
        self.remote = remote
        # The operator's start/stop wait in the status as a level: act on its rising edge (and on
        # one that already waits when the controller connects).
        level = st.operator_command
        if level != self.operator_level or first:
            if level == wire.OPERATOR_START:
                self.pending = "start"
            elif level == wire.OPERATOR_STOP:
                self.pending = "stop"
        self.operator_level = level
        if self.latched and self.phase != IDLE:
            self.phase = IDLE
            self.out("open_all", cause="latched")

    def on_operator(self, op):
        """"start" or "stop" seen on the events service."""
        self.pending = op

    def on_sample(self, sim_time_ns, currents_a):
        s = self.s
        if self.last_sim_ns is None:
            dt_s = self.tick_ns * 1e-9
        else:
            dt_s = max(sim_time_ns - self.last_sim_ns, 0) * 1e-9
        self.last_sim_ns = sim_time_ns
        for d, i in enumerate(currents_a):
            i = i if i == i and abs(i) != float("inf") else 0.0
            self.theta_a2[d] += dt_s * (i * i - self.theta_a2[d]) / s.thermal_tau_s

        op, self.pending = self.pending, None
        if not self.remote:
            return
        if op is not None:
            self.operator(op)

        # Start sequencer: the main drives follow the auxiliary one.
        if self.phase == AUX_ONLY:
            elapsed = max(sim_time_ns - self.aux_since_ns, 0)
            aux = currents_a[AUX_DRIVE]
            if elapsed >= s.main_delay_ns and aux < s.aux_release_ratio * s.rated_current_a:
                self.phase = ALL_ON
                self.out("close_mains", aux_current_a=aux)
            elif elapsed >= s.start_timeout_ns:
                self.open_all("start_timeout")
                self.set_request(REQUEST_START_FAILED)

        # Load supervisor, 1: the thermal image stops before the relay would trip.
        pickup = self.pickup_a2()
        hot = max(range(wire.DRIVES), key=lambda d: self.theta_a2[d])
        theta = self.theta_a2[hot]
        if self.phase != IDLE and theta >= s.thermal_stop_fraction * pickup:
            self.open_all("thermal", drive=hot, thermal_fraction=theta / pickup)
            self.set_request(REQUEST_THERMAL_STOP)
        elif self.request == REQUEST_THERMAL_STOP and theta < s.thermal_restart_fraction * pickup:
            self.set_request(REQUEST_NONE)

        # Load supervisor, 2: above I_pn for too long asks the operator to cut the load.
        above = any(i > s.overload_pickup_a for i in currents_a)
        if self.phase == ALL_ON and self.running and above:
            self.below_since_ns = None
            if self.above_since_ns is None:
                self.above_since_ns = sim_time_ns
            if sim_time_ns - self.above_since_ns > s.cut_load_after_ns and self.request == REQUEST_NONE:
                self.set_request(REQUEST_CUT_LOAD)
        else:
            self.above_since_ns = None
            if self.request == REQUEST_CUT_LOAD:
                if self.below_since_ns is None:
                    self.below_since_ns = sim_time_ns
                if sim_time_ns - self.below_since_ns > s.cut_load_after_ns:
                    self.below_since_ns = None
                    self.set_request(REQUEST_NONE)

    def operator(self, op):
        if op == "stop":
            if self.phase != IDLE:
                self.open_all("operator")
            return
        if self.phase != IDLE:
            return
        if self.latched:
            self.out("start_refused", reason="a trip or e-stop is latched: reset first")
        elif any(t > self.s.thermal_restart_fraction * self.pickup_a2() for t in self.theta_a2):
            self.out("start_refused", reason="a thermal image is still above its restart level")
        else:
            if self.request == REQUEST_START_FAILED:
                self.set_request(REQUEST_NONE)
            self.phase = AUX_ONLY
            self.aux_since_ns = self.last_sim_ns or 0
            self.out("close_aux")

    def open_all(self, cause, **detail):
        self.phase = IDLE
        self.above_since_ns = None
        self.out("open_all", cause=cause, **detail)

    def set_request(self, code):
        if self.request != code:
            self.request = code
            self.out("request", code=code, meaning=REQUEST_NAMES.get(code, "unknown"))


def iox_config():
    """The iceoryx2 config the Rust side uses: defaults, with SCRAPER_IOX_PREFIX / _ROOT."""
    cfg = iox2.config.default()
    prefix = os.environ.get(wire.PREFIX_ENV)
    root = os.environ.get(wire.ROOT_ENV)
    if prefix:
        cfg.global_cfg.prefix = iox2.FileName.new(prefix)
    if root:
        cfg.global_cfg.root_path = iox2.Path.new(root)
    return cfg


def node_alive(cfg, instance):
    """Whether a live simulator node serves ``instance``."""
    want = wire.node_name(instance)
    for state in iox2.Node.list(iox2.ServiceType.Ipc, cfg):
        if isinstance(state, iox2.NodeState.Alive):
            details = state[0].details
            if details is not None and details.name.as_str() == want:
                return True
    return False


class Bus:
    """The controller's ports on scraper/<instance>/…, each opened with the wire-version check."""

    def __init__(self, instance, cfg, patience_s=0.0):
        self.instance = instance
        self.cfg = cfg
        local = node_alive(cfg, instance)
        # On a host without the node (or with SCRAPER_HMI_TRANSPORT=pubsub) its status says;
        # its first two statuses may take what is left of --wait-node (a loaded link).
        self.by_status = presence.by_status(cfg, instance, local)
        self.presence = presence.Presence(first_window_ns=int(patience_s * 1e9))
        if not local and not self.by_status:
            raise NoNode(instance)
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new("scraper-controller-py"))
            .config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        verifier = iox2.AttributeVerifier.new().require(
            iox2.AttributeKey.new(wire.WIRE_VERSION_KEY), iox2.AttributeValue.new(str(wire.WIRE_VERSION))
        )
        self.verifier = verifier
        self.samples_svc = self.pubsub(wire.SAMPLES, wire.Sample)
        self.status_svc = self.pubsub(wire.STATUS, wire.Status)
        self.events_svc = self.pubsub(wire.EVENTS, wire.Event)
        self.control_svc = self.pubsub(wire.CONTROL, wire.ControlCommand)
        self.samples = self.samples_svc.subscriber_builder().buffer_size(SAMPLE_BUFFER).create()
        self.status = self.status_svc.subscriber_builder().buffer_size(STATUS_BUFFER).create()
        self.events = self.events_svc.subscriber_builder().buffer_size(EVENT_BUFFER).create()
        self.control = self.control_svc.publisher_builder().max_loaned_samples(2).create()
        try:
            tick = (
                self.node.service_builder(iox2.ServiceName.new(wire.service_name(instance, wire.TICK)))
                .event()
                .open_with_attributes(verifier)
            )
        except iox2.EventOpenError as e:
            raise self.open_failure(wire.TICK, iox2.MessagingPattern.Event, e) from None
        self.tick_svc = tick
        self.ticks = tick.listener_builder().create()

    def alive(self):
        """Whether the node is there (by its status: alive until a window without a new one)."""
        if self.by_status:
            return self.presence.alive() is not False
        return node_alive(self.cfg, self.instance)

    def pubsub(self, leaf, payload):
        name = iox2.ServiceName.new(wire.service_name(self.instance, leaf))
        try:
            return self.node.service_builder(name).publish_subscribe(payload).open_with_attributes(self.verifier)
        except iox2.PublishSubscribeOpenError as e:
            raise self.open_failure(leaf, iox2.MessagingPattern.PublishSubscribe, e) from None

    def open_failure(self, leaf, pattern, e):
        """Names both wire versions when the service has another one, like the Rust client."""
        name = wire.service_name(self.instance, leaf)
        try:
            details = iox2.Service.details(iox2.ServiceName.new(name), self.cfg, pattern, iox2.ServiceType.Ipc)
        except Exception:  # noqa: BLE001 -- the explanation is best effort
            details = None
        if details is not None:
            for key, value in attributes(details):
                if key == wire.WIRE_VERSION_KEY and value != str(wire.WIRE_VERSION):
                    return RuntimeError(
                        f"{name} speaks wire version {value}, this program version "
                        f"{wire.WIRE_VERSION}: rebuild one of them"
                    )
        if "DoesNotExist" in repr(e) or not node_alive(self.cfg, self.instance):
            return NoNode(self.instance)
        return RuntimeError(f"cannot open {name}: {e!r}")


def _get(obj, attr):
    """A property of the binding, or the result of its getter method (it has both kinds)."""
    v = getattr(obj, attr)
    return v() if callable(v) else v


def attributes(details):
    """(key, value) text pairs of a service's attributes."""
    values = _get(_get(details, "attributes"), "values")
    return [(_get(a, "key").to_string(), _get(a, "value").to_string()) for a in values]


def receive_all(sub, cls, into):
    """Copies every payload waiting on ``sub`` into the deque ``into`` (the loan is released
    at once)."""
    while True:
        s = sub.receive()
        if s is None:
            return
        into.append(cls.from_buffer_copy(s.payload().contents))
        s.delete()


class Lead:
    """How many ticks ahead of the sample it answers a command is aimed, learnt from the node's
    "past tick" rejections of this controller's commands: 1 on the node's host, a few more when
    the answer crosses a link (the same rule as bus/src/controller/lead.rs). It grows by the
    lateness plus a tick, at most doubling (or +4) a step, once per rejection of a command sent
    after the last growth, up to MAX_LEAD_TICKS; it never shrinks."""

    MAX_LEAD_TICKS = 100

    def __init__(self):
        self.ticks = 1
        self.settled_heartbeat = 0

    def on_event(self, e, sent_heartbeat):
        """The new lead when ``e`` is a past-tick rejection of one of our later commands."""
        ours = (e.kind == wire.EVENT_CONTROL_REJECTED and e.source == wire.SOURCE_CONTROLLER
                and e.reason == wire.REASON_PAST_TICK
                and self.settled_heartbeat < e.arg1 <= sent_heartbeat)
        if not ours or self.ticks >= self.MAX_LEAD_TICKS:
            return None
        late = max(e.tick - e.arg0, 0)
        self.ticks = min(self.ticks + min(late + 1, max(self.ticks, 4)), self.MAX_LEAD_TICKS)
        self.settled_heartbeat = sent_heartbeat
        return self.ticks


class Controller:
    """Pairs each sample with its status and the events up to its tick, hands them to the logic,
    and answers sample k with the command for tick k + lead (1 on the node's host; see
    bus/src/controller/mod.rs and Lead)."""

    def __init__(self, bus, settings, margin_s, out):
        self.bus = bus
        self.margin_s = margin_s
        self.out = out
        self.logic = Logic(settings, self.logic_out)
        self.lead = Lead()
        self.heartbeat = 0
        self.sample_q = collections.deque()
        self.status_q = collections.deque()
        self.event_q = collections.deque()
        self.newest_status = None
        self.next_tick = None  # the next tick the node steps, as far as the logic has seen
        self.sent_for = None  # the tick of the last command answering a sample or a status
        self.time_mode = wire.TIME_REALTIME
        self.connected = False
        self.notified = False
        now = time.monotonic()
        self.last_sample_at = self.last_send_at = self.last_node_check = now
        self.samples = self.commands = self.keepalives = 0
        self.last_tick = None
        self.node_rejected = 0
        self.at = (0, 0)

    def logic_out(self, kind, **detail):
        self.out({"tick": self.at[0], "sim_time_s": self.at[1] / 1e9, "action": kind, **detail})

    def poll(self):
        """One wait for the next tick and its work. Returns False when the node is gone."""
        try:
            if self.bus.ticks.timed_wait(iox2.Duration.from_secs_f64(self.margin_s)):
                self.notified = True
        except iox2.ListenerWaitError:
            # A signal interrupted the wait; the caller looks at its flag.
            return True
        # Samples first: every status and event of an earlier tick was published before them.
        receive_all(self.bus.samples, wire.Sample, self.sample_q)
        n = len(self.status_q)
        receive_all(self.bus.status, wire.Status, self.status_q)
        for i in range(n, len(self.status_q)):
            self.bus.presence.seen(self.status_q[i])
        if len(self.status_q) > n:
            self.newest_status = self.status_q[-1].tick
        receive_all(self.bus.events, wire.Event, self.event_q)

        answered = None
        while self.sample_q:
            s = self.sample_q[0]
            # Complete once its status has arrived, or a later sample (so the status was lost).
            have_status = self.newest_status is not None and self.newest_status >= s.tick
            complete = have_status or s.tick < self.sample_q[-1].tick
            if not complete:
                break
            self.sample_q.popleft()
            self.feed(s)
            answered = s.tick
        if answered is None and not self.sample_q:
            while self.status_q:
                self.status_once(self.status_q.popleft())

        now = time.monotonic()
        if answered is not None:
            self.last_sample_at = now
        if self.time_mode == wire.TIME_LOCKSTEP:
            # The node waits for the command for its next tick (the first one too, announced by a
            # "ready" status): send it once, in local control as well (it paces the node).
            if self.next_tick is not None and (self.sent_for is None or self.sent_for < self.next_tick):
                self.send_for(self.next_tick)
        elif answered is not None:
            # Realtime: answer only after a tick notification (the history sample is stale).
            if self.logic.remote and self.notified:
                self.send_for(answered + self.lead.ticks)
        elif self.logic.remote and self.time_mode == wire.TIME_REALTIME and now - self.last_send_at >= self.margin_s:
            self.send(wire.FOR_NEXT_TICK)
            self.keepalives += 1
        if now - self.last_sample_at >= NODE_CHECK_S and now - self.last_node_check >= NODE_CHECK_S:
            self.last_node_check = now
            if not self.bus.alive():
                return False
        return True

    def feed(self, s):
        while self.event_q and self.event_q[0].tick <= s.tick:
            e = self.event_q.popleft()
            grown = self.lead.on_event(e, self.heartbeat)
            if grown is not None:
                self.out({"tick": e.tick, "action": "lead", "lead_ticks": grown})
            if e.source == wire.SOURCE_HMI and e.accepted == 1:
                if e.kind == wire.EVENT_START:
                    self.logic.on_operator("start")
                elif e.kind == wire.EVENT_STOP:
                    self.logic.on_operator("stop")
        while self.status_q and self.status_q[0].tick <= s.tick:
            self.status_once(self.status_q.popleft())
        self.samples += 1
        self.last_tick = s.tick
        self.next_tick = s.tick + 1
        self.at = (s.tick, s.sim_time_ns)
        self.logic.on_sample(s.sim_time_ns, (s.i0_a, s.i1_a, s.i2_a))

    def status_once(self, st):
        if not self.connected:
            self.connected = True
            self.out({
                "connected": True,
                "tick": st.tick,
                "control_mode": "remote" if st.control_mode == wire.CONTROL_REMOTE else "local",
                "time_mode": {0: "realtime", 1: "afap", 2: "paused", 3: "lockstep"}.get(st.time_mode, "unknown"),
            })
        self.time_mode = st.time_mode
        self.next_tick = st.health.ticks
        self.node_rejected = st.rejected_commands
        self.at = (st.tick, st.sim_time_ns)
        self.logic.on_status(st)

    def command(self, for_tick, closed=None):
        self.heartbeat += 1
        c = wire.ControlCommand()
        c.for_tick = for_tick
        c.heartbeat = self.heartbeat
        for d, on in enumerate(self.logic.closed() if closed is None else closed):
            c.control_voltage[d] = on
            c.contactor[d] = on
        c.operator_request = self.logic.request
        return c

    def send_for(self, k):
        self.sent_for = k
        self.commands += 1
        self.send(k)

    def send(self, for_tick):
        self.last_send_at = time.monotonic()
        self.bus.control.send_copy(self.command(for_tick))

    def shutdown(self):
        """Opens every drive before the process leaves: at the next tick in realtime, at the tick
        after the last one answered in lockstep."""
        if not self.logic.remote:
            return
        lockstep = self.time_mode == wire.TIME_LOCKSTEP and self.sent_for is not None
        for_tick = self.sent_for + 1 if lockstep else wire.FOR_NEXT_TICK
        self.bus.control.send_copy(self.command(for_tick, closed=[0, 0, 0]))


def parse_duration_s(text):
    """``20ms``, ``1.5s``, ``2m``, ``250us``; a bare number is seconds."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(ns|us|ms|s|m|h)?\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"`{text}` is no duration: use e.g. 20ms, 1.5s, 2m")
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0, "m": 60.0, "h": 3600.0, None: 1.0}[m.group(2)]
    return float(m.group(1)) * scale


def positive(text):
    v = float(text)
    if not v > 0.0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"{text}: must be above 0")
    return v


def text_line(n):
    if "connected" in n:
        extra = "" if n["control_mode"] == "remote" else " (waiting for remote control)"
        return f"connected at tick {n['tick']}: {n['control_mode']} control, {n['time_mode']}{extra}"
    a = n["action"]
    what = {
        "took_over": lambda: f"took over the drives ({n.get('phase')})",
        "close_aux": lambda: "start: closing the auxiliary drive",
        "close_mains": lambda: f"closing the main drives (auxiliary drive at {n['aux_current_a']:.0f} A)",
        "open_all": lambda: (
            f"opening every drive: thermal image of drive {n['drive']} at {100 * n['thermal_fraction']:.1f} % of trip"
            if n["cause"] == "thermal" else f"opening every drive ({n['cause']})"
        ),
        "start_refused": lambda: f"start refused: {n['reason']}",
        "request": lambda: f"operator request {n['code']}: {n['meaning']}",
    }[a]()
    return f"tick {n['tick']} ({n['sim_time_s']:.3f} s): {what}"


def main(argv=None):
    p = argparse.ArgumentParser(description="Python controller for a scraper-sim node in remote control.")
    p.add_argument("--instance", default="default", help="instance name of the node (scraper/<instance>/…)")
    p.add_argument("--json", action="store_true", help="one JSON object per line instead of text")
    p.add_argument("--watchdog-margin", type=parse_duration_s, default=0.02,
                   help="in realtime: resend the current frame after this long without a sample (default 20ms)")
    p.add_argument("--wait-node", type=parse_duration_s, default=0.0,
                   help="wait this long for the node to come up (default: exit 3 at once)")
    p.add_argument("--rated-current-a", type=positive, default=268.0, help="I_n of the motors, A")
    p.add_argument("--overload-pickup-a", type=positive, default=321.6, help="I_pn, the relay's overload pickup, A")
    p.add_argument("--thermal-tau", type=parse_duration_s, default=284.0, help="τ of the relay's thermal image")
    args = p.parse_args(argv)
    if not args.thermal_tau > 0.0:
        p.error("--thermal-tau must be above 0")

    def out(n):
        print(json.dumps(n) if args.json else text_line(n), flush=True)

    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))

    try:
        presence.transport()
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    cfg = iox_config()
    t0 = time.monotonic()
    try:
        while True:
            try:
                bus = Bus(args.instance, cfg, max(args.wait_node - (time.monotonic() - t0), 0.0))
                break
            except NoNode:
                if time.monotonic() - t0 >= args.wait_node or stop:
                    raise
                time.sleep(0.05)
        settings = Settings(args.rated_current_a, args.overload_pickup_a, args.thermal_tau)
        ctl = Controller(bus, settings, max(args.watchdog_margin, 0.001), out)
        gone = False
        while not stop:
            if not ctl.poll():
                gone = True
                break
        if not gone:
            ctl.shutdown()
    except NoNode:
        msg = (f"no simulator on instance `{args.instance}` (start one with "
               f"`scraper-sim run --instance {args.instance}`)")
        if args.json:
            print(json.dumps({"error": msg, "no_simulator": True}), flush=True)
        print(f"error: {msg}", file=sys.stderr)
        return 3
    summary = {
        "exit": "node_gone" if gone else "signal",
        "samples": ctl.samples,
        "commands": ctl.commands,
        "keepalives": ctl.keepalives,
        "last_tick": ctl.last_tick,
        "node_rejected": ctl.node_rejected,
    }
    if args.json:
        print(json.dumps(summary), flush=True)
    else:
        print(f"controller.py `{args.instance}`: {ctl.samples} samples, {ctl.commands} commands, "
              f"{ctl.keepalives} keep-alives, rejected by the node so far {ctl.node_rejected}; "
              + ("the node is gone" if gone else "stopped by signal, drives opened"), flush=True)
    if gone:
        print(f"error: no simulator on instance `{args.instance}` any more", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
