"""An LCM relay that injects link faults between the arms and the controller
(`dlo-drake lcm-relay`), to test what the controller rides through and what stops it.

    station bus ──forward channels (status, shape)──▶ faults ──▶ controller bus
    station bus ◀───────── back channels (the commands), unchanged ───────── controller bus

Each fault (`LinkFault`, one YAML mapping) acts on its channels within a time window, on a
random fraction of their messages (seeded per channel: the same seed injects the same faults
into the same message sequence). Kinds: `drop`; `delay` (by `delay` s); `duplicate` (a copy
`delay` s after the original); `reorder` (held until the next message on its channel has gone,
then sent `delay` s after it); `corrupt` (`num_bytes` random bytes flipped); `truncate` (cut at
a random length); `num_joints` (an lcmt_iiwa_status rewritten to `num_joints` joints, its
arrays cut or zero-padded). An arm silent from time t is `{kind: drop, channels:
[IIWA_STATUS_RIGHT], start: t}`. Faults apply in the order given. Times count from the relay's
start, or from the first message on the `start_on` channel (e.g. IIWA_COMMAND_LEFT: when the
controller starts commanding).

Drake's LCM subscriptions keep one message between two handlings (the oldest; pydrake cannot
change that queue capacity), so a copy or a swapped message that reaches a receiver before it
polls again is discarded there by LCM itself: give `duplicate` and `reorder` a `delay` of a
few ms for the receiver's own checks to see them.
"""

import collections
import dataclasses
import functools
import heapq
import json
import math
import sys
import time
import typing
import zlib
from pathlib import Path

import numpy as np
import yaml
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm, DrakeLcmInterface

from dlo_drake import stop
from dlo_drake.errors import UserError

KINDS = ("drop", "delay", "duplicate", "reorder", "corrupt", "truncate", "num_joints")
FORWARD_CHANNELS = ("IIWA_STATUS_LEFT", "IIWA_STATUS_RIGHT", "DLO_POINTS")
BACK_CHANNELS = ("IIWA_COMMAND_LEFT", "IIWA_COMMAND_RIGHT")


class LinkFaultError(UserError):
    """A fault specification or relay setting that cannot be used; the message names it."""


@dataclasses.dataclass
class LinkFault:
    """One injected fault."""

    kind: str = "drop"  # One of KINDS.
    channels: list[str] = dataclasses.field(default_factory=list)  # Empty: every forward one.
    fraction: float = 1.0  # Of the channels' messages in the window, chosen at random.
    start: float = 0.0  # Window start, s on the relay's fault clock.
    stop: float = math.inf  # Window end, s.
    # delay: the added latency; duplicate: the copy's lag; reorder: the lag after the next, s.
    delay: float = 0.05
    num_joints: int = 6  # num_joints: the joint count the status is rewritten to.
    num_bytes: int = 1  # corrupt: bytes flipped per message.


def parse_fault(text: str) -> LinkFault:
    """A LinkFault from a YAML (or JSON) mapping, e.g. '{kind: drop, fraction: 0.2}'.

    Raises:
        LinkFaultError: naming the field and what was expected.
    """
    where = f"--fault {text}"
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as error:
        problem = str(error).splitlines()[0]
        raise LinkFaultError(f"{where}: not valid YAML: {problem}") from None
    if not isinstance(raw, dict):
        raise LinkFaultError(f"{where}: expected a mapping such as {{kind: drop, fraction: 0.1}}")
    types = typing.get_type_hints(LinkFault)
    values = {}
    for key, value in raw.items():
        if key not in types:
            raise LinkFaultError(f"{where}: unknown field {key!r} (known: {', '.join(types)})")
        values[key] = _convert(value, types[key], f"{where}: {key}")
    fault = LinkFault(**values)
    problem = _fault_problem(fault)
    if problem:
        raise LinkFaultError(f"{where}: {problem}")
    return fault


def _convert(value, kind, where: str):
    if kind is float and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if kind is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if kind is str and isinstance(value, str):
        return value
    if kind == list[str] and isinstance(value, list) and all(isinstance(v, str) for v in value):
        return value
    expected = {float: "a number", int: "an integer", str: "a name"}.get(kind, "a list of names")
    raise LinkFaultError(f"{where} must be {expected}, got {value!r}")


def _fault_problem(fault: LinkFault) -> str | None:
    if fault.kind not in KINDS:
        return f"kind must be one of {', '.join(KINDS)}, got {fault.kind!r}"
    if not 0.0 <= fault.fraction <= 1.0:
        return f"fraction must be in [0, 1], got {fault.fraction}"
    if not (0.0 <= fault.start < fault.stop):
        return f"the window must have 0 <= start < stop, got start {fault.start}, stop {fault.stop}"
    if not (0.0 <= fault.delay < math.inf):
        return f"delay must be a finite number of seconds >= 0, got {fault.delay}"
    if fault.num_joints < 0:
        return f"num_joints must be >= 0, got {fault.num_joints}"
    if fault.num_bytes < 1:
        return f"num_bytes must be >= 1, got {fault.num_bytes}"
    return None


def rewrite_num_joints(data: bytes, num_joints: int) -> bytes | None:
    """The lcmt_iiwa_status in `data` with `num_joints` joints (arrays cut or zero-padded), or
    None when `data` is not a status."""
    try:
        message = lcmt_iiwa_status.decode(data)
    except Exception:
        return None
    for field in lcmt_iiwa_status.__slots__:
        if field not in ("utime", "num_joints"):
            values = list(getattr(message, field))[:num_joints]
            setattr(message, field, values + [0.0] * (num_joints - len(values)))
    message.num_joints = num_joints
    return message.encode()


class _Channel:
    """One forwarded channel's random stream, reorder hold and counts."""

    def __init__(self, name: str, seed: int):
        self.rng = np.random.default_rng([seed, zlib.crc32(name.encode())])
        self.held: list[tuple[float, bytes]] = []  # Reordered (lag, message)s: after the next.
        self.counts: collections.Counter = collections.Counter()
        self.last_forwarded_at: float | None = None  # Wall clock (time.time()), s.
        self.last_intact_at: float | None = None  # The latest unmodified one forwarded, s.

    def stats(self) -> dict:
        return {
            **self.counts,
            "last_forwarded_at": self.last_forwarded_at,
            "last_intact_at": self.last_intact_at,
        }


class FaultRelay:
    """Forwards LCM traffic between two buses with faults (see the module docstring).

    Args:
        station: the arms' bus (the robots' drivers or the fake station).
        controller: the controller's bus.
        faults: applied in order to every message of the forward channels.
        forward_channels: the channels forwarded from the station to the controller.
        back_channels: the channels forwarded from the controller to the station, unchanged.
        seed: the random seed.
        start_on: the fault clock starts at the first message on this channel (either bus);
            None: at the relay's creation.
        clock: a monotonic clock, s.
    """

    def __init__(
        self,
        station: DrakeLcmInterface,
        controller: DrakeLcmInterface,
        faults: list[LinkFault],
        *,
        forward_channels: typing.Sequence[str] = FORWARD_CHANNELS,
        back_channels: typing.Sequence[str] = BACK_CHANNELS,
        seed: int = 0,
        start_on: str | None = None,
        clock: typing.Callable[[], float] = time.monotonic,
    ):
        self._station, self._controller = station, controller
        self._faults = faults
        both = set(forward_channels) & set(back_channels)
        if both:
            raise LinkFaultError(f"channels both forward and back: {', '.join(sorted(both))}")
        self._start_on = start_on
        self._clock = clock
        self._origin = None if start_on else clock()
        self._channels = {name: _Channel(name, seed) for name in forward_channels}
        self._back_counts: collections.Counter = collections.Counter()
        self._pending: list[tuple[float, int, str, bytes, bool]] = []  # A heap by due time.
        self._sequence = 0
        # One subscription per channel: each keeps its own pending message (see above).
        for channel in forward_channels:
            station.Subscribe(channel, functools.partial(self._on_station, channel))
        for channel in back_channels:
            controller.Subscribe(channel, functools.partial(self._on_back, channel))

    def fault_time(self) -> float | None:
        """Seconds on the fault clock, None before it starts."""
        return None if self._origin is None else self._clock() - self._origin

    def step(self, timeout_ms: int = 1) -> None:
        """Handle what arrived on both buses (waiting up to `timeout_ms` on the station's) and
        send what is due."""
        self._station.HandleSubscriptions(timeout_ms)
        self._controller.HandleSubscriptions(0)
        self._send_due()

    def run(self, duration: float = math.inf) -> dict:
        """Relay for `duration` s or until a stop is requested (dlo_drake.stop); the stats."""
        end = self._clock() + duration
        with stop.running():
            while not stop.requested() and self._clock() < end:
                self.step()
        return self.stats()

    def stats(self) -> dict:
        """Per channel: messages received, forwarded and hit by each kind of fault, and the wall
        times (time.time(), s) of the latest one forwarded and of the latest intact one."""
        return {
            "forward": {name: channel.stats() for name, channel in self._channels.items()},
            "back": dict(self._back_counts),
        }

    def _note(self, channel: str) -> None:
        if self._origin is None and channel == self._start_on:
            self._origin = self._clock()

    def _on_back(self, channel: str, data: bytes) -> None:
        self._note(channel)
        self._back_counts[channel] += 1
        self._station.Publish(channel, data)

    def _on_station(self, name: str, data: bytes) -> None:
        self._note(name)
        channel = self._channels[name]
        channel.counts["received"] += 1
        copies = [(0.0, data)]  # (lag, message) to send.
        hold = False
        now_s = self.fault_time()
        for fault in self._faults:
            if not copies:
                break
            if now_s is None or not (fault.start <= now_s < fault.stop):
                continue
            if fault.channels and name not in fault.channels:
                continue
            if channel.rng.random() >= fault.fraction:
                continue
            channel.counts[fault.kind] += 1
            if fault.kind == "drop":
                copies = []
            elif fault.kind == "duplicate":
                copies = [c for lag, d in copies for c in ((lag, d), (lag + fault.delay, d))]
            elif fault.kind == "delay":
                copies = [(lag + fault.delay, d) for lag, d in copies]
            elif fault.kind == "reorder":
                copies, hold = [(lag + fault.delay, d) for lag, d in copies], True
            else:
                copies = [(lag, self._damage(fault, d, channel.rng)) for lag, d in copies]
        if hold:
            channel.held.extend(copies)
            return
        now = self._clock()
        for lag, copy in copies:
            self._push(now + lag, name, copy, copy == data)
        if copies and channel.held:  # The next message has gone: the held ones follow it.
            sent = now + copies[0][0]
            for lag, copy in channel.held:
                self._push(sent + lag, name, copy, False)
            channel.held = []

    @staticmethod
    def _damage(fault: LinkFault, data: bytes, rng: np.random.Generator) -> bytes:
        """`data` corrupted, truncated or rewritten to another joint count."""
        if fault.kind == "corrupt":
            return _flip(data, fault.num_bytes, rng)
        if fault.kind == "truncate":
            return data[: rng.integers(0, len(data))]
        return rewrite_num_joints(data, fault.num_joints) or data

    def _push(self, due: float, channel: str, data: bytes, intact: bool) -> None:
        heapq.heappush(self._pending, (due, self._sequence, channel, data, intact))
        self._sequence += 1

    def _send_due(self) -> None:
        now = self._clock()
        while self._pending and self._pending[0][0] <= now:
            _, _, name, data, intact = heapq.heappop(self._pending)
            self._controller.Publish(name, data)
            channel = self._channels[name]
            channel.counts["forwarded"] += 1
            channel.last_forwarded_at = time.time()
            if intact:
                channel.last_intact_at = channel.last_forwarded_at


def _flip(data: bytes, num_bytes: int, rng: np.random.Generator) -> bytes:
    """`data` with `num_bytes` random bytes XORed with random non-zero values."""
    flipped = bytearray(data)
    for index in rng.integers(0, len(flipped), size=min(num_bytes, len(flipped))):
        flipped[index] ^= int(rng.integers(1, 256))
    return bytes(flipped)


def relay_command(
    *,
    station_url: str,
    controller_url: str,
    faults: list[str],
    forward_channels: list[str],
    back_channels: list[str],
    seed: int,
    start_on: str | None,
    duration: float,
    stats_path: Path | None,
) -> dict:
    """`dlo-drake lcm-relay`: parse, relay until stopped, write and return the stats.

    Raises:
        LinkFaultError: a fault, URL or path that cannot be used, named.
    """
    parsed = [parse_fault(text) for text in faults]
    if stats_path is not None and not stats_path.parent.is_dir():
        raise LinkFaultError(f"--stats {stats_path}: no such directory {stats_path.parent}")
    if station_url == controller_url:
        raise LinkFaultError(
            f"--station-url and --controller-url are both {station_url}: the relay needs two "
            "buses (another port or address)"
        )
    buses = []
    for option, url in (("--station-url", station_url), ("--controller-url", controller_url)):
        try:
            buses.append(DrakeLcm(url))
        except RuntimeError as error:
            raise LinkFaultError(f"{option} {url}: {error}") from None
    relay = FaultRelay(
        *buses,
        parsed,
        forward_channels=forward_channels,
        back_channels=back_channels,
        seed=seed,
        start_on=start_on,
    )
    print(
        f"dlo-drake: lcm relay {station_url} -> {controller_url} with {len(parsed)} faults; "
        "stop with Ctrl-C",
        file=sys.stderr,
    )
    stats = relay.run(duration)
    text = json.dumps(stats, indent=2) + "\n"
    if stats_path is not None:
        try:
            stats_path.write_text(text)
        except OSError as error:
            raise LinkFaultError(f"--stats {stats_path}: cannot write: {error}") from None
    counts = {
        name: {key: value for key, value in channel.items() if not key.startswith("last_")}
        for name, channel in stats["forward"].items()
    }
    print(f"dlo-drake: lcm relay stopped: {json.dumps(counts)}", file=sys.stderr)
    return stats
