"""A Foxglove WebSocket protocol client (foxglove.sdk.v1, formerly foxglove.websocket.v1) for
tests/gateway_foxglove.rs, written from the protocol's specification with `websockets`, not the server.

  watch --url ws://HOST:PORT --topic /scraper/samples --seconds S
      connects with the subprotocol, waits for the advertisements of the five channels (each with
      its JSON Schema), subscribes to TOPIC and counts its messages for S seconds; prints one JSON
      line: the advertised topics, the server info, the ticks received, the log times.
  stall --url ws://HOST:PORT --topic /scraper/samples
      a raw socket with a small receive buffer: handshake, subscribe, then never read again; sends
      a ping every 200 ms and reports when the server has dropped the connection (its RST).
"""

import argparse
import base64
import json
import os
import socket
import struct
import sys
import time

# The foxglove crate's server speaks the protocol under its current name; a client offers the
# old name beside it, as the apps do.
SUBPROTOCOL = "foxglove.sdk.v1"
LEGACY = "foxglove.websocket.v1"
TOPICS = ["/scraper/samples", "/scraper/truth", "/scraper/status", "/scraper/events", "/scraper/alarms"]
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02
PATIENCE_S = 120.0


def fail(why):
    print(f"foxglove_client: {why}", file=sys.stderr)
    sys.exit(1)


def check_advertisement(ch):
    """Each channel: json encoding, a jsonschema schema that parses to an object schema."""
    if ch.get("encoding") != "json":
        fail(f"{ch['topic']}: encoding {ch.get('encoding')!r}, not json")
    if ch.get("schemaEncoding") != "jsonschema":
        fail(f"{ch['topic']}: schemaEncoding {ch.get('schemaEncoding')!r}")
    schema = json.loads(ch["schema"])
    if schema.get("type") != "object" or not schema.get("properties"):
        fail(f"{ch['topic']}: the schema is not an object schema with properties")
    return sorted(schema["properties"])


def watch(args):
    from websockets.sync.client import connect

    with connect(args.url, subprotocols=[LEGACY, SUBPROTOCOL], max_size=None, open_timeout=30) as ws:
        if ws.subprotocol != SUBPROTOCOL:
            fail(f"negotiated subprotocol {ws.subprotocol!r}")
        server_info, channels = None, {}
        t0 = time.monotonic()
        while server_info is None or not all(t in channels for t in TOPICS):
            if time.monotonic() - t0 > PATIENCE_S:
                fail(f"advertisements incomplete: {sorted(channels)}")
            msg = ws.recv(timeout=PATIENCE_S)
            if isinstance(msg, bytes):
                continue
            m = json.loads(msg)
            if m["op"] == "serverInfo":
                server_info = m
            elif m["op"] == "advertise":
                for ch in m["channels"]:
                    channels[ch["topic"]] = ch
        fields = {t: check_advertisement(channels[t]) for t in TOPICS}
        ws.send(json.dumps({"op": "subscribe",
                            "subscriptions": [{"id": 7, "channelId": channels[args.topic]["id"]}]}))
        ticks, log_time_is_sim_time, times = [], True, 0
        started = None
        while started is None or time.monotonic() - started < args.seconds:
            msg = ws.recv(timeout=PATIENCE_S)
            if not isinstance(msg, bytes):
                continue
            if msg[0] == OP_TIME:
                times += 1
                continue
            if msg[0] != OP_MESSAGE_DATA:
                continue
            sub, log_time = struct.unpack_from("<IQ", msg, 1)
            if sub != 7:
                fail(f"a message for subscription {sub}")
            payload = json.loads(msg[13:])
            if started is None:
                started = time.monotonic()
            ticks.append(payload["tick"])
            if "sim_time_ns" in payload and payload["sim_time_ns"] != log_time:
                log_time_is_sim_time = False
        print(json.dumps({
            "subprotocol": ws.subprotocol,
            "server_info": server_info.get("metadata", {}),
            "capabilities": server_info.get("capabilities", []),
            "topics": sorted(channels),
            "fields": fields,
            "ticks": ticks,
            "log_time_is_sim_time": log_time_is_sim_time,
            "time_messages": times,
        }))


def frame(opcode, payload):
    """A masked client frame (RFC 6455 5.3), payload under 126 bytes or 16-bit length."""
    mask = os.urandom(4)
    n = len(payload)
    head = bytes([0x80 | opcode]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n))
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


class Frames:
    """Reads the server's (unmasked) frames from a blocking socket."""

    def __init__(self, sock, rest):
        self.sock, self.buf = sock, rest

    def need(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                fail("the server closed the connection during the handshake")
            self.buf += chunk

    def next(self):
        self.need(2)
        opcode, n = self.buf[0] & 0x0F, self.buf[1] & 0x7F
        at = 2
        if n == 126:
            self.need(4)
            n, at = struct.unpack_from(">H", self.buf, 2)[0], 4
        elif n == 127:
            self.need(10)
            n, at = struct.unpack_from(">Q", self.buf, 2)[0], 10
        self.need(at + n)
        payload, self.buf = self.buf[at:at + n], self.buf[at + n:]
        return opcode, payload


def tcp_state(sock):
    return sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_INFO, 104)[0]


def stall(args):
    host, port = args.url.removeprefix("ws://").rstrip("/").rsplit(":", 1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.settimeout(PATIENCE_S)
    sock.connect((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                  f"Sec-WebSocket-Protocol: {LEGACY}, {SUBPROTOCOL}\r\n\r\n").encode())
    buf = b""
    while b"\r\n\r\n" not in buf:
        chunk = sock.recv(4096)
        if not chunk:
            fail("no handshake reply")
        buf += chunk
    head, rest = buf.split(b"\r\n\r\n", 1)
    if not head.startswith(b"HTTP/1.1 101") or SUBPROTOCOL.encode() not in head:
        fail(f"handshake refused: {head[:200]!r}")
    frames, channel = Frames(sock, rest), None
    while channel is None:
        opcode, payload = frames.next()
        if opcode == 0x1:
            m = json.loads(payload)
            if m["op"] == "advertise":
                channel = next((c["id"] for c in m["channels"] if c["topic"] == args.topic), None)
    sub = json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": channel}]})
    sock.sendall(frame(0x1, sub.encode()))
    # From here on nothing is read: the receive window closes and stays closed.
    t0 = time.monotonic()
    while tcp_state(sock) == 1:  # TCP_ESTABLISHED
        if time.monotonic() - t0 > PATIENCE_S:
            fail("still connected: the server never dropped the stalled client")
        time.sleep(0.2)
        try:
            sock.sendall(frame(0x9, b"still here"))
        except OSError:
            break
    print(json.dumps({"dropped": True, "after_s": round(time.monotonic() - t0, 2), "state": tcp_state(sock)}))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["watch", "stall"])
    p.add_argument("--url", required=True)
    p.add_argument("--topic", default="/scraper/samples")
    p.add_argument("--seconds", type=float, default=2.0)
    args = p.parse_args()
    watch(args) if args.mode == "watch" else stall(args)


if __name__ == "__main__":
    main()
