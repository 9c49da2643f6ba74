"""A simulator node's presence, the rule of bus/src/client/presence.rs and bus/src/client.rs.

On the node's host the node's process is in iceoryx2's node list (a hung node counts as alive).
On a host without it (no local node, no ``hmi`` service, but ``hmi_request`` mirrored by a link
tunnel), or with ``SCRAPER_HMI_TRANSPORT=pubsub``, only its published services arrive: the node
is alive while a status newer than the one before has arrived within 5 × its status period
(0.5 s … 10 s). A status taken late (it waited in a buffer, or is the history) does not count
as new: the smallest (arrival here − the node's stamp) is the clocks' offset, and the newest
stamp plus that offset is when the node last published, in this host's time.
"""

import os
import time

import iceoryx2 as iox2

import wire

PRESENCE_PERIODS = 5
MIN_WINDOW_NS = 500_000_000
MAX_WINDOW_NS = 10_000_000_000
FIRST_WINDOW_NS = 1_000_000_000
TRANSPORTS = ("auto", "pubsub", "request-response")


def transport():
    """``SCRAPER_HMI_TRANSPORT`` (unset or empty: auto); ValueError on anything else."""
    t = os.environ.get(wire.HMI_TRANSPORT_ENV) or "auto"
    if t not in TRANSPORTS:
        raise ValueError(f"{wire.HMI_TRANSPORT_ENV}={t}: expected auto, pubsub or request-response")
    return t


def service_exists(cfg, instance, leaf, pattern):
    try:
        name = iox2.ServiceName.new(wire.service_name(instance, leaf))
        return bool(iox2.Service.does_exist(name, cfg, pattern, iox2.ServiceType.Ipc))
    except Exception:  # noqa: BLE001 -- a service that cannot be looked at is not there
        return False


def by_status(cfg, instance, local_alive):
    """Whether the node's presence is judged by its status (a host without the node)."""
    t = transport()
    if t != "auto":
        return t == "pubsub"
    return (not local_alive
            and not service_exists(cfg, instance, wire.HMI, iox2.MessagingPattern.RequestResponse)
            and service_exists(cfg, instance, wire.HMI_REQUEST, iox2.MessagingPattern.PublishSubscribe))


def window_ns(st):
    """How long without a new status the node in the state ``st`` describes is unreachable."""
    if st.time_mode == wire.TIME_REALTIME and st.speed > 0.0:
        period = int(st.tick_ns / st.speed)
    elif st.time_mode == wire.TIME_AFAP:
        period = min(st.tick_ns, wire.IDLE_STATUS_PERIOD_NS)
    else:
        period = wire.IDLE_STATUS_PERIOD_NS
    return min(max(PRESENCE_PERIODS * period, MIN_WINDOW_NS), MAX_WINDOW_NS)


class Presence:
    """Fed every status the controller takes; says whether the node is there."""

    def __init__(self, first_window_ns=FIRST_WINDOW_NS):
        self.newest = None
        self.distinct = 0
        self.offset_ns = 0
        self.since_ns = time.monotonic_ns()
        # Until two distinct statuses arrived (the first may be the history), whatever the
        # first one's window says.
        self.first_window_ns = max(first_window_ns, FIRST_WINDOW_NS)
        self.window_ns = self.first_window_ns

    def seen(self, st, now_ns=None):
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        stamp = st.wall_time_ns
        offset = now_ns - stamp
        if self.newest is not None and stamp == self.newest:
            pass
        elif self.newest is not None and stamp > self.newest:
            self.newest = stamp
            self.distinct = 2
            self.offset_ns = min(self.offset_ns, offset)
        else:
            self.newest, self.distinct, self.offset_ns = stamp, 1, offset
        self.window_ns = window_ns(st)

    def alive(self, now_ns=None):
        """True (alive), False (unreachable), or None (watching for less than a window)."""
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        if self.newest is not None and self.distinct >= 2:
            return now_ns - (self.newest + self.offset_ns) <= self.window_ns
        if now_ns - self.since_ns <= self.first_window_ns:
            return None
        return False
