#!/usr/bin/env python3
"""Side-by-side speed of the routes2report AVM and NREL FASTSim 3 on UDDS at a 0.1 s step.

Both run in this one invocation on the same machine with RUST_BACKTRACE unset (FASTSim builds
error values on its success path and runs 6-15x slower with it set). FASTSim: `pip install
fastsim`; its bundled UDDS resampled to 0.1 s, `SimDrive(veh, cyc, params).walk()` with trace
misses allowed, its conventional, hybrid and electric example vehicles, timed twice: history
off (`veh.set_save_interval(None)`: results only, the fair match for our untraced run) and
history on (`save_interval` 1, FASTSim's default: every step's state kept, the match for our
full trace). routes2report: the `avm_timing` example on the reference UDDS trace (same
schedule), resampled to 0.1 s inside, untraced, with the report's chart trace and with a full
per-step trace.

Usage: python3 bench/fastsim_speed.py [--repeats N]   (from the repository root)
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.pop("RUST_BACKTRACE", None)
ROOT = Path(__file__).resolve().parent.parent
UDDS = ROOT.parent / "shared" / "reference" / "cycles" / "udds.csv"
FASTSIM_VEHICLES = [
    ("conventional", "2012_Ford_Fusion.yaml"),
    ("hybrid", "2016_TOYOTA_Prius_Two.yaml"),
    ("electric", "2020 Chevrolet Bolt EV thrml.yaml"),
    ("electric", "2016 Nissan Leaf 30 kWh thrml.yaml"),
]


def time_fastsim(repeats):
    import fastsim as fsim

    cycle = fsim.Cycle.from_resource("udds.csv").resample(0.1)
    params = fsim.SimParams.default().to_dict()
    params["trace_miss_opts"] = "Allow"
    params = fsim.SimParams.from_dict(params)
    steps = cycle.len() - 1
    rows = []
    for kind, name in FASTSIM_VEHICLES:
        variants = {}
        for history, interval in (("off", None), ("on", 1)):
            vehicle = fsim.Vehicle.from_resource(name)
            vehicle.set_save_interval(interval)
            variants[history] = vehicle
        times = {"off": [], "on": []}
        # Interleaved, so that load on a shared machine hits both alike.
        for _ in range(repeats):
            for history, vehicle in variants.items():
                sim = fsim.SimDrive(vehicle, cycle, params)
                start = time.perf_counter()
                sim.walk()
                times[history].append(time.perf_counter() - start)
        for history in ("off", "on"):
            median = statistics.median(times[history])
            rows.append({"tool": "fastsim", "vehicle": name, "mode": kind, "recording": f"history {history}",
                         "steps": steps, "median_run_ms": median * 1e3, "ns_per_step": median * 1e9 / steps})
    return rows


def time_routes2report(repeats):
    subprocess.run(["cargo", "build", "--release", "--example", "avm_timing", "-q"], cwd=ROOT, check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "release" / "examples" / "avm_timing"
    out = subprocess.run([str(exe), str(UDDS), str(repeats)], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    if not UDDS.exists():
        sys.exit(f"skipped: {UDDS.name} not found in the shared reference data")
    ours = time_routes2report(max(args.repeats, 200))
    try:
        theirs = time_fastsim(args.repeats)
    except ImportError:
        theirs = []
        print("FASTSim is not installed (pip install fastsim): only routes2report timed", file=sys.stderr)
    print(f"{'tool':<14} {'vehicle':<36} {'mode':<13} {'recording':<12} {'steps':>6} {'median ms/run':>14} "
          f"{'ns/step':>9}")
    for row in ours + theirs:
        print(f"{row['tool']:<14} {row['vehicle']:<36} {row['mode']:<13} {row['recording']:<12} {row['steps']:>6} "
              f"{row['median_run_ms']:>14.3f} {row['ns_per_step']:>9.1f}")
    if theirs:
        def ours_ns(vehicle, mode, recording):
            return next(r["ns_per_step"] for r in ours
                        if r["vehicle"] == vehicle and r["mode"] == mode and r["recording"] == recording)

        pairs = [("conventional", ("x5-40e", "ice")), ("hybrid", ("x5-40e", "hybrid")),
                 ("electric", ("leaf-ze0", "electric"))]
        print("\nratio FASTSim / routes2report per step (same cycle, same step, same run):")
        print("  like for like: FASTSim history off vs our untraced run; history on vs our full trace")
        for kind, (vehicle, mode) in pairs:
            for row in theirs:
                if row["mode"] == kind:
                    ours_recording = "none" if row["recording"] == "history off" else "full"
                    print(f"  {kind:<13} {row['vehicle']:<36} {row['recording']:<12} "
                          f"{row['ns_per_step'] / ours_ns(vehicle, mode, ours_recording):8.1f}x")


if __name__ == "__main__":
    main()
