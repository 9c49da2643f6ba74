#!/usr/bin/env python3
"""An independent OPC UA client (asyncua) for the tests and the bench of the OPC UA gateway.

Each mode connects to ``--url`` (anonymous unless ``--user``/``--password``), finds the
namespace ``urn:scraper-sim:<instance>`` and prints one JSON object per line on stdout:

- ``browse``: the browse tree under Objects/ScraperConveyor (paths of browse names), the
  EngineeringUnits and EURange of the analog variables, and a read of every variable;
- ``subscribe``: subscribes at ``--ms`` to the chain speed and the tick and counts the data
  changes received for ``--seconds``;
- ``call METHOD [ARG ...]``: calls a method of ScraperConveyor asking for diagnostics, and
  prints its status, output arguments and diagnostic text (arguments: numbers are Doubles,
  anything else a String);
- ``remote``: runs the conveyor in remote control through the writable variables and a
  Heartbeat that changes every 10 ms: once the run state is Stopped (after a reset), closes
  drive 2, then drives 0 and 1 after 0.6 s; prints ``{"running": true}`` once the run state is
  Running, and keeps beating until killed;
- ``bad``: every bad input (read-only write, wrong types, unknown fault id, out-of-range
  magnitude, too many subscriptions, a second writer while another session owns the outputs)
  with the status code each one got, and a write once the owner's session has closed;
- ``endpoints``: the server's endpoints (policy, mode, user token types), without a session;
- ``sessions N``: opens sessions until one is refused, and prints the refusal;
- ``latency``: ``--clients`` sessions subscribe to ``Plc/sample_wall_time_ns`` at 10 ms; each
  notification's CLOCK_MONOTONIC arrival minus the node's publication time is a latency sample;
  prints p50/p99 in µs after ``--seconds``.

Exit codes: 0 done, 1 the server misbehaved or is unreachable, 2 bad usage.
"""

import argparse
import asyncio
import json
import sys
import time

from asyncua import Client, ua
from asyncua.ua.ua_binary import struct_from_binary
from asyncua.ua.uaerrors import UaStatusCodeError

ROOT = "ScraperConveyor"


def out(**kv):
    print(json.dumps(kv), flush=True)


class Conn:
    def __init__(self, args):
        self.args = args
        self.client = Client(args.url, timeout=10)
        if args.user:
            self.client.set_user(args.user)
            self.client.set_password(args.password or "")

    async def __aenter__(self):
        await self.client.connect()
        self.ns = await self.client.get_namespace_index(f"urn:scraper-sim:{self.args.instance}")
        self.root = await self.client.nodes.objects.get_child(f"{self.ns}:{ROOT}")
        return self

    async def __aexit__(self, *exc):
        try:
            await self.client.disconnect()
        except Exception:  # noqa: BLE001 - the server may already be gone
            pass

    async def node(self, path):
        """A node by its browse-name path below ScraperConveyor (``Drives/Drive0/contactor``)."""
        return await self.root.get_child([f"{self.ns}:{p}" for p in path.split("/")])

    async def call(self, method, args):
        """Calls with ReturnDiagnostics set: (status name, outputs, diagnostic text)."""
        m = await self.root.get_child(f"{self.ns}:{method}")
        req = ua.CallRequest()
        req.RequestHeader.ReturnDiagnostics = 0x3FF
        cm = ua.CallMethodRequest()
        cm.ObjectId = self.root.nodeid
        cm.MethodId = m.nodeid
        cm.InputArguments = [variant(a) for a in args]
        req.Parameters.MethodsToCall = [cm]
        data = await self.client.uaclient.session._send_request(req)
        resp = struct_from_binary(ua.CallResponse, data)
        resp.ResponseHeader.ServiceResult.check()
        r = resp.Results[0]
        diag = ""
        if resp.DiagnosticInfos:
            diag = resp.DiagnosticInfos[0].AdditionalInfo or ""
        outputs = [v.Value for v in (r.OutputArguments or [])]
        return r.StatusCode.name, outputs, diag


def variant(a):
    if isinstance(a, ua.Variant):
        return a
    try:
        return ua.Variant(float(a), ua.VariantType.Double)
    except ValueError:
        return ua.Variant(str(a), ua.VariantType.String)


async def walk(node, prefix, acc):
    for child in await node.get_children(refs=ua.ObjectIds.HierarchicalReferences):
        name = (await child.read_browse_name()).Name
        cls = await child.read_node_class()
        path = f"{prefix}/{name}" if prefix else name
        if cls == ua.NodeClass.Variable and name in ("EngineeringUnits", "EURange", "InputArguments",
                                                    "OutputArguments"):
            continue
        acc.append((path, child, cls))
        if cls == ua.NodeClass.Object:
            await walk(child, path, acc)


async def browse(c):
    acc = []
    await walk(c.root, "", acc)
    paths, values, units, ranges, writable = [], {}, {}, {}, []
    for path, node, cls in acc:
        paths.append(path)
        if cls != ua.NodeClass.Variable:
            continue
        dv = await node.read_data_value(raise_on_bad_status=False)
        v = dv.Value.Value if dv.Value is not None else None
        values[path] = v if isinstance(v, (int, float, str, bool)) else None
        if (await node.read_attribute(ua.AttributeIds.AccessLevel)).Value.Value & 2:
            writable.append(path)
        try:
            eu = await (await node.get_child("0:EngineeringUnits")).read_value()
            rng = await (await node.get_child("0:EURange")).read_value()
        except ua.UaError:
            continue
        units[path] = {"symbol": eu.DisplayName.Text, "unit_id": eu.UnitId, "namespace": eu.NamespaceUri}
        ranges[path] = [rng.Low, rng.High]
    tdef = await (await c.node("Chain/v_n_m_s")).read_type_definition()
    out(paths=paths, values=values, units=units, ranges=ranges, writable=writable,
        analog_type=tdef.to_string())


class Counter:
    def __init__(self):
        self.changes = {}
        self.values = {}

    def datachange_notification(self, node, val, data):
        k = node.nodeid.to_string()
        self.changes[k] = self.changes.get(k, 0) + 1
        self.values.setdefault(k, set()).add(val)


async def subscribe(c, ms, seconds):
    h = Counter()
    sub = await c.client.create_subscription(ms, h)
    speed = await c.node("Chain/v_n_m_s")
    tick = await c.node("Plc/tick")
    await sub.subscribe_data_change([speed, tick], sampling_interval=ms)
    await asyncio.sleep(seconds)
    out(speed_changes=h.changes.get(speed.nodeid.to_string(), 0),
        tick_changes=h.changes.get(tick.nodeid.to_string(), 0),
        speed_values=len(h.values.get(speed.nodeid.to_string(), ())),
        revised_ms=sub.parameters.RequestedPublishingInterval)
    await sub.delete()


async def remote(c):
    cv = [await c.node(f"Drives/Drive{d}/control_voltage") for d in range(3)]
    k = [await c.node(f"Drives/Drive{d}/contactor") for d in range(3)]
    hb = await c.node("Plc/Heartbeat")
    state = await c.node("Plc/run_state")
    on = ua.Variant(True, ua.VariantType.Boolean)
    beat = 0
    t_aux = None
    mains = False
    running = False
    while True:
        beat = (beat + 1) % 1_000_000
        await hb.write_value(ua.Variant(beat, ua.VariantType.UInt32))
        s = await state.read_value()
        if t_aux is None and s == "Stopped":
            for n in (cv[2], k[2]):
                await n.write_value(on)
            t_aux = time.monotonic()
            out(action="close", drives=[2])
        if t_aux is not None and not mains and time.monotonic() - t_aux > 0.6:
            for d in (0, 1):
                await cv[d].write_value(on)
                await k[d].write_value(on)
            mains = True
            out(action="close", drives=[0, 1])
        if not running and s == "Running":
            running = True
            out(running=True, speed_m_s=await (await c.node("Chain/v_n_m_s")).read_value())
        await asyncio.sleep(0.01)


async def status_of(coro):
    try:
        await coro
        return "Good"
    except UaStatusCodeError as e:
        return ua.StatusCode(e.code).name


async def bad(c):
    r = {}
    speed = await c.node("Chain/v_n_m_s")
    r["write_read_only"] = await status_of(speed.write_value(ua.Variant(1.0, ua.VariantType.Double)))
    r["write_unit_property"] = await status_of(
        (await speed.get_child("0:EURange")).write_value(ua.Variant(1.0, ua.VariantType.Double)))
    k0 = await c.node("Drives/Drive0/contactor")
    r["write_wrong_type"] = await status_of(k0.write_value(ua.Variant("yes", ua.VariantType.String)))
    hb = await c.node("Plc/Heartbeat")
    r["heartbeat_as_double"] = await status_of(hb.write_value(ua.Variant(1.5, ua.VariantType.Double)))
    r["inject_unknown_id"] = (await c.call("InjectFault", ["U9", 0.5]))[0::2]
    r["inject_out_of_range"] = (await c.call("InjectFault", ["U2", 1e9]))[0::2]
    r["inject_wrong_type"] = (await c.call("InjectFault", [ua.Variant(2, ua.VariantType.Int32), 0.5]))[0]
    r["set_load_out_of_range"] = (await c.call("SetLoad", [5.0, 0.0]))[0]
    subs = []
    try:
        for _ in range(50):
            subs.append(await c.client.create_subscription(100, Counter()))
        r["too_many_subscriptions"] = "Good"
    except UaStatusCodeError as e:
        r["too_many_subscriptions"] = ua.StatusCode(e.code).name
    r["subscriptions_granted"] = len(subs)
    for s in subs:
        await s.delete()
    # One owner at a time: a second session's write is refused until the owner's session closes.
    async with Conn(c.args) as other:
        hb2 = await other.node("Plc/Heartbeat")
        r["owner_writes"] = await status_of(hb.write_value(ua.Variant(1, ua.VariantType.UInt32)))
        r["second_writer"] = await status_of(hb2.write_value(ua.Variant(5, ua.VariantType.UInt32)))
        await c.client.disconnect()
        await asyncio.sleep(0.3)
        r["after_the_owner_left"] = await status_of(hb2.write_value(ua.Variant(6, ua.VariantType.UInt32)))
    out(**r)


async def sessions(args, n):
    open_, refused = [], None
    try:
        for _ in range(n):
            cl = Client(args.url, timeout=10)
            try:
                await cl.connect()
            except UaStatusCodeError as e:
                refused = ua.StatusCode(e.code).name
                break
            open_.append(cl)
    finally:
        granted = len(open_)
        for cl in open_:
            await cl.disconnect()
    out(granted=granted, refused=refused)


class Latency:
    def __init__(self, samples):
        self.samples = samples
        self.last = None

    def datachange_notification(self, node, val, data):
        now = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
        if val and val != self.last:
            self.last = val
            self.samples.append((now - val) / 1000.0)


async def latency(args):
    conns = [Conn(args) for _ in range(args.clients)]
    samples = []
    for c in conns:
        await c.__aenter__()
        sub = await c.client.create_subscription(10, Latency(samples))
        await sub.subscribe_data_change([await c.node("Plc/sample_wall_time_ns")], sampling_interval=10)
    await asyncio.sleep(0.5)
    samples.clear()
    await asyncio.sleep(args.seconds)
    got = sorted(samples)
    for c in conns:
        await c.__aexit__()
    if not got:
        out(error="no notifications")
        sys.exit(1)

    def pct(p):
        return got[min(len(got) - 1, int(p * len(got)))]

    out(clients=args.clients, samples=len(got), p50_us=pct(0.50), p99_us=pct(0.99), max_us=got[-1])


async def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mode", choices=["browse", "subscribe", "call", "remote", "bad", "sessions", "latency", "endpoints"])
    p.add_argument("rest", nargs="*", help="call: METHOD [ARG ...]; sessions: N")
    p.add_argument("--url", required=True)
    p.add_argument("--instance", required=True)
    p.add_argument("--user")
    p.add_argument("--password")
    p.add_argument("--ms", type=float, default=50.0)
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--clients", type=int, default=1)
    args = p.parse_intermixed_args(argv)
    if args.mode == "sessions":
        return await sessions(args, int(args.rest[0]) if args.rest else 100)
    if args.mode == "latency":
        return await latency(args)
    if args.mode == "endpoints":
        eps = await Client(args.url, timeout=10).connect_and_get_server_endpoints()
        return out(endpoints=[{"policy": e.SecurityPolicyUri.split("#")[-1], "mode": e.SecurityMode.name,
                               "tokens": [t.TokenType.name for t in e.UserIdentityTokens]} for e in eps])
    async with Conn(args) as c:
        if args.mode == "browse":
            await browse(c)
        elif args.mode == "subscribe":
            await subscribe(c, args.ms, args.seconds)
        elif args.mode == "call":
            if not args.rest:
                p.error("call needs a METHOD")
            status, outputs, diag = await c.call(args.rest[0], args.rest[1:])
            out(status=status, outputs=outputs, diagnostic=diag)
        elif args.mode == "remote":
            await remote(c)
        elif args.mode == "bad":
            await bad(c)


if __name__ == "__main__":
    try:
        asyncio.run(main())
    except (OSError, asyncio.TimeoutError, ua.UaError) as e:
        print(f"opcua_client: {e!r}", file=sys.stderr)
        sys.exit(1)
