"""Cost of camera frames: lcmt_image_array codecs, the LCM round trip, the reader thread, ports.

Measures dlo_drake/perception/lcm_images.py and frame_sources.py on synthetic top-view frames
(dlo_drake/testing.py: shape U, noise sigma 2 grey levels) at 640x480 and 1280x720:

1. codecs: `encode_image_array` and `decode_color_image` for jpeg (quality 90), png, zlib and
   raw, the compressions alternating call by call: message size, median and p99 of each call,
   and the JPEG's PSNR (the lossless ones are checked to decode to the very pixels).
2. round trip: publish -> an `LcmImageSource` holds the decoded frame (its `last_utime` is the
   message's), over memq:// (one LCM in the process) and udpm:// (ttl=0: nothing leaves the
   host) with the socket's default receive buffer and with ``&recv_buf_size=4194304``. A
   message not held within 100 ms is lost. The publishing thread polls every 0.1 ms: the
   figures' resolution. Without the larger buffer LCM prints its "kernel UDP receive buffer is
   very small" warning on stderr: expected, it is the case measured.
3. reader thread: the process CPU an idle reader takes (with minus without, the main thread
   asleep), and the diagram thread (a pure-Python loop) beside an idle reader and beside a
   reader decoding a 30 Hz 640x480 JPEG stream from a publisher process, against the loop
   alone: its rate, its share of the wall time on a CPU (the rest it waited for the GIL or a
   core), and the CPU the other threads took meanwhile (the reader's GIL time is at most
   that). With and without alternate (ABBA) in 0.15 s phases, each ratio taken per pair; the
   frames the streaming reader decoded per s.
4. ports: ``color_image`` evaluated at a new time (the cache recomputes) of an LCM source
   holding a frame, and of a PNG folder and an MJPG video where every evaluation is a new frame
   (read, decode, convert to RGBA, copy); each against `vfp.detect` on the same frame, the two
   called alternately. The folder and video are written into a temporary directory.

    .venv/bin/python benchmarks/frame_sources.py [--repeats 50] [--messages 30] [--rounds 16]

About 50 s. Prints the tables (markdown) and writes every figure, the settings and the
environment to benchmarks/frame_sources.json (``--out``). Times in ms; a p99 of 50 calls is
about their largest.
"""

import argparse
import contextlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from importlib.metadata import version
from pathlib import Path

import cv2
import numpy as np
from common import ROOT, log, summarize
from pydrake.lcm import DrakeLcm

from dlo_drake.perception import vfp
from dlo_drake.perception.frame_sources import LcmImageSource, open_frame_source
from dlo_drake.perception.lcm_images import COMPRESSIONS, decode_color_image, encode_image_array
from dlo_drake.testing import Camera, Scene, render

SIZES = {
    "640x480": dict(camera=Camera((640, 480), 700.0), cable_width_px=7.0, marker_radius_px=12.0),
    "1280x720": dict(camera=Camera((1280, 720), 1100.0), cable_width_px=9.0, marker_radius_px=18.0),
}
NUM_POINTS = 10  # VFP points of the vfp.detect comparison.
BIG_BUFFER = "&recv_buf_size=4194304"  # 4 MB: this machine's net.core.rmem_max.
LOSS_TIMEOUT_S = 0.1  # A message not held this long after its publish is lost, s.
POLL_S = 1e-4  # The publishing thread's poll for the held frame, s.
GAP_S = 0.01  # Pause between round-trip messages, s.
WARMUP = 3  # Untimed calls (or messages) before each timed series.
STREAM_HZ = 30.0
PLAYBACK_PERIOD_S = 0.1  # Frame period of the folder and video sources, s.
SIDES = ("alone", "with")  # The diagram thread without and with a reader.
PHASE_S = 0.15  # Wall time of one alone or with phase of the reader figures, s.

_PUBLISHER = """\
import sys, time
import numpy as np
from pydrake.lcm import DrakeLcm
from dlo_drake.perception.lcm_images import encode_image_array
url, channel, path, rate = sys.argv[1:]
lcm, bgr, period = DrakeLcm(url), np.load(path), 1.0 / float(rate)
due, count = time.monotonic(), 0
while True:
    count += 1
    lcm.Publish(channel, encode_image_array(bgr, count))
    due += period
    time.sleep(max(0.0, due - time.monotonic()))
"""


def percentiles(seconds) -> dict:
    """Median and p99 of durations, ms, and their count."""
    ms = np.asarray(seconds, dtype=float) * 1e3
    if ms.size == 0:
        return {"median_ms": None, "p99_ms": None, "n": 0}
    return {
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "n": int(ms.size),
    }


def udpm(port: int, big_buffer: bool = False) -> str:
    """A host-local multicast LCM URL (ttl=0)."""
    return f"udpm://239.255.76.67:{port}?ttl=0" + (BIG_BUFFER if big_buffer else "")


def bench_frames() -> dict:
    """The BGR frame of each size."""
    return {
        size: render(Scene(family="U", noise_sigma=2.0, **kw)).image for size, kw in SIZES.items()
    }


def codec_costs(frames: dict, repeats: int) -> list[dict]:
    """Per size and compression: the message's bytes, encode and decode times, JPEG's PSNR."""
    rows = []
    for size, bgr in frames.items():
        rgba = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)
        times = {c: ([], []) for c in COMPRESSIONS}
        messages = {}
        for call in range(WARMUP + repeats):
            for compression in COMPRESSIONS:
                start = time.perf_counter()
                data = encode_image_array(bgr, call, compression=compression)
                encoded = time.perf_counter()
                decoded, _ = decode_color_image(data)
                done = time.perf_counter()
                if call >= WARMUP:
                    times[compression][0].append(encoded - start)
                    times[compression][1].append(done - encoded)
                messages[compression] = (data, decoded)
        for compression, (encode, decode) in times.items():
            data, decoded = messages[compression]
            error = decoded.astype(float) - rgba
            if compression != "jpeg" and np.any(error):
                raise SystemExit(f"{size} {compression}: the decoded pixels differ from the sent")
            mse = float(np.mean(error[..., :3] ** 2))
            rows.append(
                {
                    "size": size,
                    "compression": compression,
                    "bytes": len(data),
                    "psnr_db": 10 * np.log10(255.0**2 / mse) if mse else None,
                    "encode": percentiles(encode),
                    "decode": percentiles(decode),
                }
            )
    return rows


def held_latencies(publisher, source, channel, bgr, compression, messages) -> tuple[list, int]:
    """Publish `messages` frames one at a time; (times until each is held, s; how many were
    not held within LOSS_TIMEOUT_S)."""
    latencies, lost = [], 0
    for k in range(1, WARMUP + messages + 1):
        data = encode_image_array(bgr, k, compression=compression)
        before = source.frames_received
        start = time.monotonic()
        publisher.Publish(channel, data)
        while not (source.last_utime == k and source.frames_received > before):
            if time.monotonic() - start > LOSS_TIMEOUT_S:
                break
            time.sleep(POLL_S)
        held = time.monotonic() - start
        if k > WARMUP:
            if source.last_utime == k:
                latencies.append(held)
            else:
                lost += 1
        time.sleep(GAP_S)
    return latencies, lost


def round_trips(frames: dict, messages: int, port: int) -> list[dict]:
    """Publish -> held, per size, compression (jpeg, raw) and transport."""
    rows = []
    for size, bgr in frames.items():
        for compression in ("jpeg", "raw"):
            for transport in ("memq", "udpm", "udpm+recv_buf_size"):
                channel = f"BENCH_{compression}_{size}".upper()
                if transport == "memq":
                    publisher = source_lcm = DrakeLcm("memq://")
                else:
                    big = transport != "udpm"
                    publisher, source_lcm = DrakeLcm(udpm(port + big)), udpm(port + big, big)
                with LcmImageSource(channel, 1.0, source_lcm) as source:
                    latencies, lost = held_latencies(
                        publisher, source, channel, bgr, compression, messages
                    )
                rows.append(
                    {
                        "size": size,
                        "compression": compression,
                        "transport": transport,
                        "held": percentiles(latencies),
                        "lost": lost,
                        "sent": messages,
                    }
                )
                log(f"round trip {size} {compression} {transport}: lost {lost}/{messages}")
    return rows


def alternate(measure, rounds: int) -> list[tuple]:
    """(`measure(False)`, `measure(True)`) per round, run in ABBA order so that a drifting load
    weighs on both alike."""
    pairs = []
    for r in range(rounds):
        results = {}
        for with_reader in (False, True) if r % 2 == 0 else (True, False):
            results[with_reader] = measure(with_reader)
        pairs.append((results[False], results[True]))
    return pairs


def diagram_thread(seconds: float) -> dict:
    """The diagram thread's work for `seconds` on this thread: a pure-Python loop
    (sum(range(1000))). Its iterations per s of wall time; its share of the wall time on a CPU
    (thread CPU time / wall: the rest it waited, for the GIL or for a core); the CPU the
    process's other threads (the reader) took meanwhile, as a share of one core."""
    start, cpu, process = time.perf_counter(), time.thread_time(), time.process_time()
    count = 0
    while time.perf_counter() - start < seconds:
        sum(range(1000))
        count += 1
    wall, cpu = time.perf_counter() - start, time.thread_time() - cpu
    return {
        "loop_rate": count / wall,
        "on_cpu": cpu / wall,
        "other_threads_cpu": (time.process_time() - process - cpu) / wall,
    }


def cpu_share(seconds: float) -> float:
    """The process's CPU time over `seconds` of wall time, the main thread asleep, as a share
    of one core."""
    cpu, wall = time.process_time(), time.perf_counter()
    time.sleep(seconds)
    return (time.process_time() - cpu) / (time.perf_counter() - wall)


@contextlib.contextmanager
def reader_if(wanted: bool, channel: str, url: str):
    """An LcmImageSource on `url` while the block runs if `wanted` (else None)."""
    if not wanted:
        yield None
        return
    with LcmImageSource(channel, 1.0, url) as source:
        time.sleep(0.05)  # The thread's start.
        yield source


@contextlib.contextmanager
def publisher_process(url: str, channel: str, bgr: np.ndarray, rate: float, folder: Path):
    """A separate process publishing `bgr` as JPEG on `channel` at `rate` Hz, the k-th message
    stamped utime = k: a camera driver."""
    path = folder / "stream_frame.npy"
    np.save(path, bgr)
    process = subprocess.Popen(
        [sys.executable, "-c", _PUBLISHER, url, channel, str(path), str(rate)]
    )
    try:
        yield process
    finally:
        process.terminate()
        process.wait(5)


def beside_reader(pairs: list[tuple]) -> dict:
    """The diagram thread alone and with a reader: each figure's summary, and the per-pair
    with / alone ratios of the loop rate and of the on-CPU share."""
    out = {
        key: {side: summarize([pair[i][key] for pair in pairs]) for i, side in enumerate(SIDES)}
        for key in pairs[0][0]
    }
    for key in ("loop_rate", "on_cpu"):
        out[f"{key}_ratio"] = summarize([w[key] / a[key] for a, w in pairs])
    return out


def reader_costs(frames: dict, rounds: int, port: int, folder: Path) -> dict:
    """Idle reader CPU; the diagram thread beside an idle and a streaming reader."""
    idle_url = udpm(port + 2)

    def idle_cpu(with_reader):
        with reader_if(with_reader, "BENCH_IDLE", idle_url):
            return cpu_share(PHASE_S)

    def idle(with_reader):
        with reader_if(with_reader, "BENCH_IDLE", idle_url):
            return diagram_thread(PHASE_S)

    cpu = alternate(idle_cpu, rounds)
    idle_pairs = alternate(idle, rounds)
    stream_url = udpm(port + 3)
    delivered = {"decoded": 0, "sent": 0, "seconds": 0.0}  # Over all the with phases.

    def stream(with_reader):
        with reader_if(with_reader, "BENCH_STREAM", stream_url) as source:
            if source is None:
                return diagram_thread(PHASE_S)
            source.wait_for_frame(5.0)
            count, sent, start = source.frames_received, source.last_utime, time.perf_counter()
            figures = diagram_thread(PHASE_S)
            delivered["decoded"] += source.frames_received - count
            delivered["sent"] += source.last_utime - sent
            delivered["seconds"] += time.perf_counter() - start
            return figures

    with publisher_process(stream_url, "BENCH_STREAM", frames["640x480"], STREAM_HZ, folder):
        time.sleep(1.0)  # Its import of pydrake.
        stream_pairs = alternate(stream, rounds)
    return {
        "idle_cpu_share": summarize([with_ - alone for alone, with_ in cpu]),
        "cpu_share_without_reader": summarize([alone for alone, _ in cpu]),
        "idle": beside_reader(idle_pairs),
        "stream": beside_reader(stream_pairs),
        "stream_hz": STREAM_HZ,
        "stream_frames": delivered,
        "stream_decoded_per_s": delivered["decoded"] / delivered["seconds"],
        "stream_sent_per_s": delivered["sent"] / delivered["seconds"],
    }


def write_playback(bgr: np.ndarray, count: int, folder: Path) -> dict:
    """A folder of `count` PNGs and an MJPG video of `count` frames; their source URIs."""
    frames_dir = folder / "frames"
    frames_dir.mkdir()
    for k in range(count):
        cv2.imwrite(str(frames_dir / f"frame_{k}.png"), bgr)
    video = folder / "frames.avi"
    height, width = bgr.shape[:2]
    writer = cv2.VideoWriter(
        str(video), cv2.VideoWriter_fourcc(*"MJPG"), 1 / PLAYBACK_PERIOD_S, (width, height)
    )
    if not writer.isOpened():
        raise SystemExit(f"OpenCV cannot write an MJPG video {video}")
    for _ in range(count):
        writer.write(bgr)
    writer.release()
    return {"png folder": f"folder:{frames_dir}", "mjpg video": f"video:{video}"}


def port_cost(source, times, bgr: np.ndarray) -> dict:
    """``color_image`` evaluated at each of `times` and vfp.detect on `bgr`, alternately."""
    context = source.CreateDefaultContext()
    port = source.GetOutputPort("color_image")
    evals, detects = [], []
    for k, t in enumerate(times):
        context.SetTime(t)
        start = time.perf_counter()
        image = port.Eval(context)
        evaluated = time.perf_counter()
        vfp.detect(bgr, NUM_POINTS)
        done = time.perf_counter()
        if image.width() != bgr.shape[1]:
            raise SystemExit(f"{source.name}: no frame at t = {t} s")
        if k >= WARMUP:
            evals.append(evaluated - start)
            detects.append(done - evaluated)
    return {
        "eval": percentiles(evals),
        "vfp_detect": percentiles(detects),
        "eval_over_detect": summarize(np.divide(evals, detects)),
    }


def port_costs(frames: dict, repeats: int, folder: Path) -> list[dict]:
    """color_image of an LCM source holding a frame, and a new frame per evaluation of a PNG
    folder and an MJPG video."""
    rows = []
    count = WARMUP + repeats
    for size, bgr in frames.items():
        lcm = DrakeLcm("memq://")
        with LcmImageSource("BENCH_PORT", 1e3, lcm) as source:
            lcm.Publish("BENCH_PORT", encode_image_array(bgr, 0, compression="raw"))
            source.wait_for_frame(2.0)
            row = port_cost(source, 1e-3 * np.arange(1, count + 1), bgr)
        rows.append({"size": size, "source": "lcm (frame held)", **row})
        playback = folder / size
        playback.mkdir()
        uris = write_playback(bgr, count, playback)
        times = PLAYBACK_PERIOD_S * np.arange(count)
        for kind, uri in uris.items():
            with open_frame_source(
                uri, period=PLAYBACK_PERIOD_S, max_age=PLAYBACK_PERIOD_S
            ) as source:
                row = port_cost(source, times, bgr)
            rows.append({"size": size, "source": f"{kind} (new frame)", **row})
        log(f"ports {size} done")
    return rows


def environment() -> dict:
    """Versions, cores, git commit and load: what the figures depend on."""
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    return {
        "python": platform.python_version(),
        "drake": version("drake"),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "opencv_threads": cv2.getNumThreads(),
        "cpus": os.cpu_count(),
        "git_head": head.stdout.strip() or None,
        "net_core_rmem_max": Path("/proc/sys/net/core/rmem_max").read_text().strip(),
    }


def ms(stats: dict, key: str) -> str:
    """A `percentiles` figure, ms, to 2 decimals."""
    value = stats[key]
    return "n/a" if value is None else f"{value:.2f}"


def spread(summary: dict, spec: str = ".3f", scale: float = 1.0) -> str:
    """'median (lo-hi)' of a `summarize` result, scaled, with what lo-hi is."""
    median, lo, hi = (summary[key] * scale for key in ("median", "lo", "hi"))
    return f"{median:{spec}} ({lo:{spec}}-{hi:{spec}}, {summary['spread']} of {summary['n']})"


def table(header: list[str], rows: list[list[str]]) -> None:
    """Print a markdown table."""
    print("\n| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


def print_tables(result: dict) -> None:
    """The figures as markdown tables (ms unless stated)."""
    table(
        ["frame", "compression", "message kB", "encode p50", "p99", "decode p50", "p99", "PSNR dB"],
        [
            [row["size"], row["compression"], f"{row['bytes'] / 1e3:.1f}"]
            + [
                ms(row[call], key)
                for call in ("encode", "decode")
                for key in ("median_ms", "p99_ms")
            ]
            + ["lossless" if row["psnr_db"] is None else f"{row['psnr_db']:.1f}"]
            for row in result["codecs"]
        ],
    )
    table(
        ["frame", "compression", "transport", "publish -> held p50", "p99", "lost"],
        [
            [
                row["size"],
                row["compression"],
                row["transport"],
                ms(row["held"], "median_ms"),
                ms(row["held"], "p99_ms"),
                f"{row['lost']}/{row['sent']}",
            ]
            for row in result["round_trips"]
        ],
    )
    reader = result["reader"]
    stream = f"{reader['stream_hz']:.0f} Hz 640x480 JPEG stream"
    table(
        ["LCM reader thread", "median (spread)"],
        [
            ["idle reader's CPU, % of a core", spread(reader["idle_cpu_share"], ".1f", 100)],
            [
                f"{stream}: frames decoded / sent per s (beside the busy diagram thread)",
                f"{reader['stream_decoded_per_s']:.1f} / {reader['stream_sent_per_s']:.1f}",
            ],
        ],
    )

    table(
        [
            "diagram thread beside",
            "loop rate / alone",
            "on-CPU share / alone",
            "other threads' CPU, % of a core, alone / with",
        ],
        [
            [
                what,
                spread(reader[key]["loop_rate_ratio"]),
                spread(reader[key]["on_cpu_ratio"]),
                " / ".join(
                    f"{reader[key]['other_threads_cpu'][side]['median'] * 100:.1f}"
                    for side in SIDES
                ),
            ]
            for key, what in (("idle", "an idle reader"), ("stream", f"a {stream}'s reader"))
        ],
    )
    table(
        ["frame", "color_image of", "eval p50", "p99", "vfp.detect p50", "eval / detect"],
        [
            [
                row["size"],
                row["source"],
                ms(row["eval"], "median_ms"),
                ms(row["eval"], "p99_ms"),
                ms(row["vfp_detect"], "median_ms"),
                spread(row["eval_over_detect"]),
            ]
            for row in result["ports"]
        ],
    )


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--repeats", type=positive_int, default=50, help="timed calls per codec and port"
    )
    parser.add_argument(
        "--messages", type=positive_int, default=30, help="messages per round-trip case"
    )
    parser.add_argument(
        "--rounds", type=positive_int, default=16, help="alone/with pairs per reader figure"
    )
    parser.add_argument("--port", type=int, default=7960, help="first of 4 udpm ports used")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "frame_sources.json")
    args = parser.parse_args()
    started = time.perf_counter()
    load_start = os.getloadavg()[0]
    frames = bench_frames()
    result = {"settings": {key: value for key, value in vars(args).items() if key != "out"}}
    log("codecs")
    result["codecs"] = codec_costs(frames, args.repeats)
    log("round trips")
    result["round_trips"] = round_trips(frames, args.messages, args.port)
    with tempfile.TemporaryDirectory(prefix="dlo_frame_sources_") as folder:
        log("reader thread")
        result["reader"] = reader_costs(frames, args.rounds, args.port, Path(folder))
        log("ports")
        result["ports"] = port_costs(frames, args.repeats, Path(folder))
    result["environment"] = environment() | {
        "load_average_1min": {"start": load_start, "end": os.getloadavg()[0]},
        "wall_s": time.perf_counter() - started,
    }
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print_tables(result)
    log(f"wrote {args.out} in {result['environment']['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
