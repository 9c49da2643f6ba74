"""ctypes mirrors of scraper-sim's wire types (bus/src/wire.rs), for iceoryx2's Python binding.

iceoryx2 connects a Python port to a Rust service only when the payload's type name, size and
alignment match. The type name comes from each class's ``type_name()`` classmethod (iceoryx2's
``get_type_name`` asks for it), the size and alignment from ctypes; every padding byte is an
explicit field, as on the Rust side, so the natural ctypes layout is the ``#[repr(C)]`` one.
``check_layout.py`` compares every size and offset with ``target/wire-layout.json``, which the
Rust layout test writes.

Service names are ``scraper/<instance>/<leaf>``; every service carries the attribute
``wire-version`` = ``WIRE_VERSION``.
"""

import ctypes

WIRE_VERSION = 3
WIRE_VERSION_KEY = "wire-version"
DRIVES = 3
# Slots of Truth.faults (indexed by fault kind; those past the catalogue stay empty).
FAULT_SLOTS = 32
HMI_TEXT_LEN = 256
REASON_LEN = 96

# Leaves of the services under scraper/<instance>/.
SAMPLES = "samples"
STATUS = "status"
CONTROL = "control"
EVENTS = "events"
TICK = "tick"
HMI = "hmi"
# Operator requests on publish-subscribe, the form that crosses hosts (bus/src/wire/routed.rs).
HMI_REQUEST = "hmi_request"
HMI_REPLY = "hmi_reply"
ALARMS = "alarms"

# Environment variables the Rust side reads for its iceoryx2 config (bus/src/services.rs).
PREFIX_ENV = "SCRAPER_IOX_PREFIX"
ROOT_ENV = "SCRAPER_IOX_ROOT"
# auto | pubsub | request-response (bus/src/client/hmi.rs); pubsub also judges the node's
# presence by its status alone, as on a host without the node.
HMI_TRANSPORT_ENV = "SCRAPER_HMI_TRANSPORT"
# While idle the node republishes Status this often (otherwise with every tick).
IDLE_STATUS_PERIOD_NS = 100_000_000


def service_name(instance: str, leaf: str) -> str:
    """``scraper/<instance>/<leaf>``."""
    return f"scraper/{instance}/{leaf}"


def node_name(instance: str) -> str:
    """The iceoryx2 node name of the simulator serving ``instance``."""
    return f"scraper-node-{instance}"


# ControlCommand.for_tick meaning "latch at the next tick boundary".
FOR_NEXT_TICK = 2**64 - 1

# Status.control_mode
CONTROL_LOCAL = 0
CONTROL_REMOTE = 1

# Status.time_mode
TIME_REALTIME = 0
TIME_AFAP = 1
TIME_PAUSED = 2
TIME_LOCKSTEP = 3

# Status.run_state (RunState::code)
RUN_STOPPED = 0
RUN_STARTING = 1
RUN_RUNNING = 2
RUN_STOPPING = 3
RUN_TRIPPED = 4
RUN_ESTOP = 5

# Status.operator_command
OPERATOR_NONE = 0
OPERATOR_START = 1
OPERATOR_STOP = 2

# DriveStatus.trip_code (TripKind::code)
TRIP_NONE = 0
TRIP_SHORT_CIRCUIT = 1
TRIP_OVERLOAD = 2
TRIP_ASYMMETRY = 3
TRIP_ESTOP = 4
TRIP_UNDERVOLTAGE = 5
TRIP_WATCHDOG = 6

# Reason codes of rejected controller commands (Status.last_reject_reason, Event.reason).
REASON_INVALID = 100
REASON_PAST_TICK = 102
REASON_TOO_FAR_AHEAD = 103
REASON_STALE_HEARTBEAT = 109
REASON_TOO_MANY = 104
# An operator request that arrived after its expires_unix_ns (CLOCK_REALTIME, ns since the epoch).
REASON_EXPIRED = 110

# Event kinds and sources the controller reads.
EVENT_START = 1
EVENT_STOP = 2
EVENT_CONTROL = 9
EVENT_WATCHDOG_EXPIRED = 10
EVENT_TRIP = 20
EVENT_CONTROL_REJECTED = 21
SOURCE_HMI = 2
SOURCE_CONTROLLER = 3


class Sample(ctypes.Structure):
    """One transducer sample per tick. ``tick`` k is the tick just stepped; ``sim_time_ns`` is
    its end, (k + 1)·dt; ``wall_time_ns`` is CLOCK_MONOTONIC at publication."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("sim_time_ns", ctypes.c_uint64),
        ("wall_time_ns", ctypes.c_uint64),
        ("m_gn_nm", ctypes.c_double),
        ("m_gp_nm", ctypes.c_double),
        ("v_n_m_s", ctypes.c_double),
        ("i0_a", ctypes.c_double),
        ("i1_a", ctypes.c_double),
        ("i2_a", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.Sample.v2"


class FaultLabel(ctypes.Structure):
    """One fault in force: ``kind`` 0 = empty slot, else the fault's code (catalogue index + 1,
    ``scraper-sim faults``), with its target: ``channel`` (index + 1), ``tendon`` (TENDON_*) and
    ``position_m`` (m from the tail sprocket)."""

    _fields_ = [
        ("kind", ctypes.c_uint8),
        ("active", ctypes.c_uint8),
        ("drive_mask", ctypes.c_uint8),
        ("channel", ctypes.c_uint8),
        ("tendon", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("onset_tick", ctypes.c_uint64),
        ("onset_ns", ctypes.c_uint64),
        ("end_ns", ctypes.c_uint64),
        ("ramp_ns", ctypes.c_uint64),
        ("magnitude", ctypes.c_double),
        ("effect", ctypes.c_double),
        ("position_m", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.FaultLabel.v3"


class Truth(ctypes.Structure):
    """The noise-free channels, the spring forces (N), motor torques (N·m) and speeds (rad/s), and the fault labels, once per tick."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("sim_time_ns", ctypes.c_uint64),
        ("m_gn_nm", ctypes.c_double),
        ("m_gp_nm", ctypes.c_double),
        ("v_n_m_s", ctypes.c_double),
        ("i0_a", ctypes.c_double),
        ("i1_a", ctypes.c_double),
        ("i2_a", ctypes.c_double),
        ("k_z", ctypes.c_double),
        ("f_max_n", ctypes.c_double),
        ("f_min_n", ctypes.c_double),
        ("me0_nm", ctypes.c_double),
        ("me1_nm", ctypes.c_double),
        ("me2_nm", ctypes.c_double),
        ("w0_rad_s", ctypes.c_double),
        ("w1_rad_s", ctypes.c_double),
        ("w2_rad_s", ctypes.c_double),
        ("fault_mask", ctypes.c_uint32),
        ("fault_count", ctypes.c_uint32),
        ("faults", FaultLabel * FAULT_SLOTS),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.Truth.v3"


class DriveStatus(ctypes.Structure):
    """One drive's switchgear in ``Status``."""

    _fields_ = [
        ("control_voltage", ctypes.c_uint8),
        ("contactor", ctypes.c_uint8),
        ("trip_code", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 5),
        ("trip_value", ctypes.c_double),
        ("trip_tick", ctypes.c_uint64),
        ("thermal_fraction", ctypes.c_double),
        ("current_a", ctypes.c_double),
        ("motor_speed_rad_s", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.DriveStatus.v2"


class LoopHealth(ctypes.Structure):
    """Health of the node's real-time loop; ``ticks`` is the index of the next tick to step."""

    _fields_ = [
        ("lateness_ns", ctypes.c_uint64 * 4),
        ("compute_ns", ctypes.c_uint64 * 4),
        ("cycle_ns", ctypes.c_uint64 * 4),
        ("ticks", ctypes.c_uint64),
        ("misses", ctypes.c_uint64),
        ("longest_miss_run", ctypes.c_uint64),
        ("overruns", ctypes.c_uint64),
        ("dropped_records", ctypes.c_uint64),
        ("fifo_granted", ctypes.c_uint8),
        ("mlock_granted", ctypes.c_uint8),
        ("affinity_granted", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 5),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.LoopHealth.v2"


class Status(ctypes.Structure):
    """Run state, control authority, switchgear and loop health, once per tick."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("sim_time_ns", ctypes.c_uint64),
        ("wall_time_ns", ctypes.c_uint64),
        ("tick_ns", ctypes.c_uint64),
        ("seed", ctypes.c_uint64),
        ("run_state", ctypes.c_uint8),
        ("control_mode", ctypes.c_uint8),
        ("time_mode", ctypes.c_uint8),
        ("estop", ctypes.c_uint8),
        ("breaker_closed", ctypes.c_uint8),
        ("numerical_fault", ctypes.c_uint8),
        ("controller_alive", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8),
        ("fault_mask", ctypes.c_uint32),
        ("operator_command", ctypes.c_uint32),
        ("controller_request", ctypes.c_uint32),
        ("last_reject_reason", ctypes.c_uint32),
        ("speed", ctypes.c_double),
        ("k_z", ctypes.c_double),
        ("controller_heartbeat", ctypes.c_uint64),
        ("rejected_commands", ctypes.c_uint64),
        ("drives", DriveStatus * DRIVES),
        ("health", LoopHealth),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.Status.v2"


class Event(ctypes.Structure):
    """What the node latched or saw, with its tick of effect."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("kind", ctypes.c_uint16),
        ("source", ctypes.c_uint8),
        ("accepted", ctypes.c_uint8),
        ("reason", ctypes.c_uint32),
        ("arg0", ctypes.c_uint64),
        ("arg1", ctypes.c_uint64),
        ("value", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.Event.v2"


class ControlCommand(ctypes.Structure):
    """A remote controller's command: latched before tick ``for_tick`` is stepped; the heartbeat
    must change from command to command; per drive 0 or 1 (anything else is rejected)."""

    _fields_ = [
        ("for_tick", ctypes.c_uint64),
        ("heartbeat", ctypes.c_uint64),
        ("control_voltage", ctypes.c_uint8 * DRIVES),
        ("contactor", ctypes.c_uint8 * DRIVES),
        ("_pad", ctypes.c_uint8 * 2),
        ("operator_request", ctypes.c_uint32),
        ("_pad2", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.ControlCommand.v2"


class HmiRequest(ctypes.Structure):
    """An operator request. ``expires_unix_ns`` is CLOCK_REALTIME (``time.time_ns()``) after
    which the node refuses it (REASON_EXPIRED) instead of applying it; 0 is refused as invalid."""

    _fields_ = [
        ("request_id", ctypes.c_uint64),
        ("expires_unix_ns", ctypes.c_uint64),
        ("kind", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("f64_args", ctypes.c_double * 4),
        ("u64_args", ctypes.c_uint64 * 4),
        ("text", ctypes.c_uint8 * HMI_TEXT_LEN),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.HmiRequest.v2"


class HmiReply(ctypes.Structure):
    """The node's answer to one ``HmiRequest``."""

    _fields_ = [
        ("request_id", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("accepted", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("reason_code", ctypes.c_uint32),
        ("value", ctypes.c_double),
        ("reason", ctypes.c_uint8 * REASON_LEN),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.HmiReply.v2"


class RoutedHmiRequest(ctypes.Structure):
    """An ``HmiRequest`` on ``hmi_request`` with its client's random id (never 0)."""

    _fields_ = [("client_id", ctypes.c_uint64), ("request", HmiRequest)]

    @staticmethod
    def type_name() -> str:
        return "scraper.RoutedHmiRequest.v2"


class RoutedHmiReply(ctypes.Structure):
    """The node's ``HmiReply`` on ``hmi_reply``, with the id of the client it answers."""

    _fields_ = [("client_id", ctypes.c_uint64), ("reply", HmiReply)]

    @staticmethod
    def type_name() -> str:
        return "scraper.RoutedHmiReply.v2"


class Alarm(ctypes.Structure):
    """A fault detector's verdict on one node tick (``scraper/<instance>/alarms``): ``alarm`` 1 or
    0, the diagnosed ``fault_code`` (1 = U1 …, 0 = none) and the detector's ``score`` (NaN when it
    has none); ``wall_time_ns`` is CLOCK_MONOTONIC at publication."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("score", ctypes.c_double),
        ("wall_time_ns", ctypes.c_uint64),
        ("alarm", ctypes.c_uint8),
        ("fault_code", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 6),
    ]

    @staticmethod
    def type_name() -> str:
        return "scraper.Alarm.v1"


# Every mirrored type, nested ones first (check_layout.py walks them).
TYPES = [
    Sample, FaultLabel, Truth, DriveStatus, LoopHealth, Status, Event, ControlCommand, HmiRequest, HmiReply,
    RoutedHmiRequest, RoutedHmiReply, Alarm,
]
