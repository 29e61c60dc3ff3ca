#!/usr/bin/env python3
"""Watch a live crill run from Python with iceoryx2's own bindings.

    pip install iceoryx2==0.10.0        # the version the Rust side uses
    python3 examples/watch.py [RUN] [--samples N] [--json] [--wait SECS]

RUN is a name `host-sim runs` lists (default: the newest live run). The script reads
the run's registry file (<tmp>/crill-iox2/*/crill-run.json) for the iceoryx2 root,
prefix and telemetry service name, opens that publish-subscribe service (payload: a
slice of u8), and prints every sample it receives, decoded (docs/SHM.md, "Watching a
run"). It exits after N samples, or when the run ends. A watcher never slows the run:
a slow reader just loses samples.
"""

import argparse
import ctypes
import gc
import glob
import json
import os
import struct
import sys
import tempfile
import time

import iceoryx2 as iox2

REGISTRY = "crill-run.json"
FORMAT = 1


def live_runs():
    """Registry entries of the runs whose host process is still the one that wrote them."""
    runs = []
    pattern = os.path.join(tempfile.gettempdir(), "crill-iox2", "*", REGISTRY)
    for path in glob.glob(pattern):
        try:
            with open(path, encoding="utf-8") as f:
                entry = json.load(f)
            with open(f"/proc/{entry['pid']}/stat", encoding="utf-8") as f:
                start = int(f.read().rsplit(")", 1)[1].split()[19])
        except (OSError, ValueError, KeyError, IndexError):
            continue  # gone, half-written or not ours
        if start == entry["pid_start"]:
            runs.append(entry)
    runs.sort(key=lambda e: (e["started_unix"], e["run"]))
    return runs


def varint(b, at):
    """An unsigned LEB128 varint (at most 5 bytes: a u32) at b[at]; (value, next index)."""
    value = 0
    for i in range(5):
        byte = b[at + i]
        value |= (byte & 0x7F) << (7 * i)
        if byte & 0x80 == 0:
            return value, at + i + 1
    raise ValueError("varint longer than 5 bytes")


def decode(b):
    """One telemetry sample (postcard): format u8, tick varint, x y heading f64 LE,
    motor u8, signal i8, lights varint, bumped bool."""
    if len(b) < 1 or b[0] != FORMAT:
        raise ValueError(f"telemetry sample of format {b[0] if b else None}, expected {FORMAT}")
    tick, at = varint(b, 1)
    x, y, heading = struct.unpack_from("<ddd", b, at)
    motor, signal = struct.unpack_from("<Bb", b, at + 24)
    lights, at = varint(b, at + 26)
    if b[at] not in (0, 1):
        raise ValueError(f"bumped byte {b[at]} is not 0 or 1")
    if at + 1 != len(b):
        raise ValueError(f"{len(b) - at - 1} bytes left after a complete sample")
    return {"tick": tick, "x": x, "y": y, "heading_deg": heading, "motor": motor,
            "signal": signal, "lights": lights, "bumped": b[at] == 1}


def find(run, wait):
    deadline = time.monotonic() + wait
    while True:
        runs = live_runs()
        hit = [e for e in runs if e["run"] == run] if run else runs[-1:]
        if hit:
            return hit[0]
        if time.monotonic() >= deadline:
            names = ", ".join(e["run"] for e in runs) or "none"
            sys.exit(f"watch.py: no live run {run or ''} (live runs: {names})")
        time.sleep(0.05)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", nargs="?", help="run name (default: the newest live run)")
    ap.add_argument("--samples", type=int, help="exit after N samples")
    ap.add_argument("--json", action="store_true", help="one JSON object per sample")
    ap.add_argument("--wait", type=float, default=10.0, help="seconds to wait for the run")
    args = ap.parse_args()

    entry = find(args.run, args.wait)
    config = iox2.config.default()
    config.global_cfg.root_path = iox2.Path.new(entry["root"])
    config.global_cfg.prefix = iox2.FileName.new(entry["prefix"])
    node = (iox2.NodeBuilder.new()
            .name(iox2.NodeName.new("watcher"))
            .config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc))
    service = (node.service_builder(iox2.ServiceName.new(entry["telemetry_service"]))
               .publish_subscribe(iox2.Slice[ctypes.c_uint8])
               .open())
    subscriber = service.subscriber_builder().create()
    print(f"watch.py: watching run {entry['run']} ({entry['controller'] or '?'}, pid {entry['pid']})",
          file=sys.stderr)

    got = 0
    idle_since = time.monotonic()
    while args.samples is None or got < args.samples:
        sample = subscriber.receive()
        if sample is None:
            if (time.monotonic() - idle_since > 0.1
                    and service.dynamic_config.number_of_publishers == 0):
                print(f"watch.py: run {entry['run']} ended after {got} samples", file=sys.stderr)
                break
            node.wait(iox2.Duration.from_millis(1))
            continue
        idle_since = time.monotonic()
        s = decode(bytes(sample.payload().as_memory_view()))
        sample.delete()
        got += 1
        if args.json:
            print(json.dumps({"run": entry["run"], **s}), flush=True)
        else:
            print(f"tick {s['tick']:>8}  x {s['x']:9.4f}  y {s['y']:9.4f}  "
                  f"heading {s['heading_deg']:8.2f}  motor {s['motor']:2}  "
                  f"signal {s['signal']:2}  lights {s['lights']}{'  bump' if s['bumped'] else ''}",
                  flush=True)
    subscriber.delete()
    del subscriber, service, node
    tidy(config, entry)


def tidy(config, entry):
    """If this watcher was the last node of the run's domain (the run ended first),
    remove what iceoryx2 0.10 leaves behind: its per-prefix node counter in /dev/shm and
    the empty root directories (host-sim does the same when it leaves last)."""
    gc.collect()  # drops the node: its files go
    if iox2.Node.list(iox2.ServiceType.Ipc, config):
        return  # someone else is still there; the last one cleans up
    for seg in glob.glob(f"/dev/shm/{entry['prefix']}*_node.*.global_mgmt"):
        try:
            os.remove(seg)
        except OSError:
            pass
    for d in ("nodes", "services", ""):
        try:
            os.rmdir(os.path.join(entry["root"], d))
        except OSError:
            pass


if __name__ == "__main__":
    main()
