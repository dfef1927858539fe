#!/usr/bin/env python3
"""Growth benchmarks: whole-command time and peak memory at 1x, 10x and 100x the work.

A change that makes cost grow faster than the work shows as a ratio column well above the work
factor. Every input is generated into a temporary folder (nothing big is ever committed); the
portfolio uses the real GPX routes of the shared reference data when present (else generated
routes). Peak memory is the child's maximum resident set (getrusage via os.wait4); times are
medians of --repeats runs.

    python3 bench/scale.py [--what simulate,drive,gpx,portfolio] [--scale 1,10,100] [--repeats 3]
        [--drive-rows 100000] [--gpx-points 20000] [--keep DIR]

- simulate: `simulate --format json` on NEDC repeated 1/10/100 times as a 1 Hz `time_s,speed_kmh`
  CSV; prints the whole-process marginal cost per 0.1 s step, (T_100 - T_1) / (99 x 11,800),
  beside the model's own per-step cost (`avm_timing` example, same binary build, same run).
- drive: the main job on a 10 Hz measured drive (time_s, speed_kmh, lat, lon, elevation_m) of
  drive-rows x scale rows (100x = 10 million rows by default).
- gpx: the main job on a generated GPX track of gpx-points x scale points (100x = 2 million).
- portfolio: 1x = 1 route x 4 profiles x 5 seeds x 5 runs (x5-40e in 4 modes + leaf-ze0) = 100
  runs with reports; 10x = 10 routes, 100x = 20 routes x 25 seeds = 10,000 runs. Also times the
  unchanged re-run.
"""
import argparse
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.pop("RUST_BACKTRACE", None)
ROOT = Path(__file__).resolve().parent.parent
REFERENCE_GPX = ROOT.parent / "shared" / "reference" / "gpx"
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
EXE = TARGET / "release" / "routes2report"
NEDC_STEPS = 11_800


def build():
    subprocess.run(["cargo", "build", "--release", "-q"], cwd=ROOT, check=True)
    subprocess.run(["cargo", "build", "--release", "-q", "--example", "avm_timing"], cwd=ROOT, check=True)


CPU_TIMES = []


def measure(args, cwd=None):
    """Runs a command; returns (wall s, peak RSS MB, exit code, stderr tail). The CPU time
    (user + system) of the run is appended to CPU_TIMES: on a shared machine it is the steadier
    measure of single-threaded work."""
    start = time.perf_counter()
    proc = subprocess.Popen(args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    CPU_TIMES.append(usage.ru_utime + usage.ru_stime)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_maxrss / 1024.0, proc.returncode, err.decode(errors="replace")[-400:]


LAST_STDERR = [""]


def median_of(repeats, args, cwd=None, before=None):
    """Median wall time and peak memory of `repeats` runs. Exit 1 (some runs failed or were
    cut short, e.g. an EV's battery on a long route) is accepted; the last run's stderr is kept
    in LAST_STDERR so the caller can say how many (a change that makes runs fail fast would
    otherwise look like a speed-up)."""
    walls, mems = [], []
    for _ in range(repeats):
        if before:
            before()
        wall, mem, code, err = measure(args, cwd)
        if code not in (0, 1):
            sys.exit(f"failed ({code}): {' '.join(map(str, args))}\n{err}")
        LAST_STDERR[0] = err
        walls.append(wall)
        mems.append(mem)
    return statistics.median(walls), max(mems)


# ---------- inputs ----------

def nedc_1hz(tmp):
    """The built-in NEDC at 1 Hz (from the tool's own trace at 0.1 s, every 10th sample)."""
    trace = tmp / "nedc_trace.csv"
    subprocess.run([str(EXE), "simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0", "--mode", "electric",
                    "--trace", str(trace)], check=True, stdout=subprocess.DEVNULL)
    lines = trace.read_text().splitlines()
    header = lines[0].split(",")
    t_col, v_col = header.index("time_s"), header.index("target_speed_mps")
    points = []
    for k, line in enumerate(lines[1:]):
        if k % 10 == 0:
            f = line.split(",")
            points.append((round(float(f[t_col])), float(f[v_col]) * 3.6))
    return points


def write_repeated_cycle(path, points, times):
    period = points[-1][0] + 1
    with open(path, "w") as out:
        out.write("time_s,speed_kmh\n")
        for rep in range(times):
            base = rep * period
            out.write("".join(f"{t + base},{v:.3f}\n" for t, v in points))


def write_drive(path, rows):
    """A 10 Hz measured drive: urban-extra-urban pattern with stops, moving along a circle."""
    pattern = []
    for v_max, cruise_s in ((50, 40), (30, 25), (90, 120), (60, 60)):
        ramp = int(v_max / 3.6 / 1.2 * 10)
        pattern += [v_max * k / ramp for k in range(ramp)]
        pattern += [v_max] * (cruise_s * 10)
        pattern += [v_max * (1 - k / ramp) for k in range(ramp)]
        pattern += [0.0] * 150
    with open(path, "w") as out:
        out.write("time_s,speed_kmh,lat,lon,elevation_m\n")
        dist = 0.0
        chunk = []
        for k in range(rows):
            v = pattern[k % len(pattern)]
            dist += v / 3.6 * 0.1
            a = dist / 20_000.0
            chunk.append(f"{k / 10:.1f},{v:.2f},{48.2 + 0.05 * math.sin(a):.6f},{16.37 + 0.08 * math.cos(a):.6f},"
                         f"{200 + 30 * math.sin(dist / 3000.0):.1f}\n")
            if len(chunk) == 100_000:
                out.write("".join(chunk))
                chunk = []
        out.write("".join(chunk))


def write_gpx(path, points):
    """A GPX track of `points` points about 2 m apart on a wandering loop, with elevation."""
    with open(path, "w") as out:
        out.write('<?xml version="1.0" encoding="UTF-8"?>\n<gpx version="1.1" creator="bench" '
                  'xmlns="http://www.topografix.com/GPX/1/1"><trk><name>bench</name><trkseg>\n')
        chunk = []
        lat, lon, heading = 35.0, 137.0, 0.0
        for k in range(points):
            heading += 0.02 * math.sin(k / 400.0)
            lat += 2.0 / 111_000.0 * math.cos(heading)
            lon += 2.0 / 91_000.0 * math.sin(heading)
            chunk.append(f'<trkpt lat="{lat:.7f}" lon="{lon:.7f}"><ele>{50 + 20 * math.sin(k / 900.0):.1f}</ele></trkpt>\n')
            if len(chunk) == 100_000:
                out.write("".join(chunk))
                chunk = []
        out.write("".join(chunk))
        out.write("</trkseg></trk></gpx>\n")


def portfolio_routes(tmp, count):
    """`count` GPX routes the tool accepts: the reference routes first, generated ones after."""
    folder = tmp / "routes"
    folder.mkdir(exist_ok=True)
    usable = []
    if REFERENCE_GPX.is_dir():
        for gpx in sorted(REFERENCE_GPX.glob("*.gpx")):
            probe = subprocess.run([str(EXE), "profile", str(gpx), "--profile", "p1", "--out", str(tmp / "probe.csv")],
                                   capture_output=True)
            if probe.returncode == 0:
                usable.append(gpx)
    names = []
    for k in range(count):
        target = folder / f"route{k:02d}.gpx"
        if k < len(usable):
            shutil.copyfile(usable[k], target)
        else:
            write_gpx(target, 2000 + 300 * k)
        names.append(target.name)
    return names


def write_manifest(tmp, routes, seeds, name):
    path = tmp / f"{name}.toml"
    path.write_text(
        f"routes = [{', '.join(repr('routes/' + r) for r in routes)}]\n"
        'vehicles = ["x5-40e", "leaf-ze0"]\nmodes = ["ice", "electric", "hybrid", "plugin"]\n'
        'profiles = ["p1-random", "p2-random", "p3-random", "p4-random"]\n'
        f"seeds = [{', '.join(str(s) for s in range(1, seeds + 1))}]\nreports = true\n"
        f'output = "{name}-out"\n'.replace("'", '"'))
    return path


# ---------- benchmarks ----------

def table(title, rows):
    print(f"\n{title}")
    print(f"  {'scale':>5} {'work':>14} {'time s':>9} {'x time':>7} {'peak MB':>9} {'x mem':>6}")
    base_t, base_m = rows[0][2], rows[0][3]
    for scale, work, t, m in rows:
        print(f"  {scale:>4}x {work:>14} {t:>9.3f} {t / base_t:>7.1f} {m:>9.1f} {m / base_m:>6.1f}")


def bench_simulate(tmp, scales, repeats):
    points = nedc_1hz(tmp)
    rows = []
    files = {}
    for s in scales:
        files[s] = tmp / f"nedc_x{s}.csv"
        write_repeated_cycle(files[s], points, s)
    # Interleave the sizes repeat by repeat so machine load hits all alike.
    walls = {s: [] for s in scales}
    cpus = {s: [] for s in scales}
    mems = {s: 0.0 for s in scales}
    for _ in range(max(repeats, 5)):
        for s in scales:
            wall, mem, code, err = measure([str(EXE), "simulate", "--cycle", str(files[s]), "--vehicle", "x5-40e",
                                            "--mode", "ice", "--format", "json"])
            if code != 0:
                sys.exit(err)
            walls[s].append(wall)
            cpus[s].append(CPU_TIMES[-1])
            mems[s] = max(mems[s], mem)
    for s in scales:
        rows.append((s, f"{s * NEDC_STEPS:,} steps", statistics.median(walls[s]), mems[s]))
    table("simulate --format json, x5-40e ICE, NEDC repeated (1 Hz CSV)", rows)
    lo, hi = min(scales), max(scales)
    if hi > lo:
        marginal = (statistics.median(walls[hi]) - statistics.median(walls[lo])) / ((hi - lo) * NEDC_STEPS) * 1e9
        marginal_cpu = (statistics.median(cpus[hi]) - statistics.median(cpus[lo])) / ((hi - lo) * NEDC_STEPS) * 1e9
        timing = subprocess.run([str(TARGET / "release" / "examples" / "avm_timing"), str(files[lo]), "100"],
                                capture_output=True, text=True, check=True).stdout
        model = [l for l in timing.splitlines() if '"x5-40e", "mode": "ice", "recording": "none"' in l]
        model_ns = float(model[0].split('"ns_per_step": ')[1].rstrip("}")) if model else float("nan")
        print(f"  whole process, marginal: {marginal:.1f} ns (wall) / {marginal_cpu:.1f} ns (CPU time) per 0.1 s step; "
              f"the model alone: {model_ns:.1f} ns/step (ratio {marginal / model_ns:.2f} wall, "
              f"{marginal_cpu / model_ns:.2f} CPU)")


def bench_main_job(tmp, scales, repeats, kind, base):
    rows = []
    for s in scales:
        n = base * s
        path = tmp / (f"drive_{n}.csv" if kind == "drive" else f"track_{n}.gpx")
        (write_drive if kind == "drive" else write_gpx)(path, n)
        out = tmp / f"reports_{kind}_{s}"
        t, m = median_of(repeats, [str(EXE), str(path), "--out", str(out)])
        rows.append((s, f"{n:,} {'rows' if kind == 'drive' else 'points'}", t, m))
        path.unlink()
        shutil.rmtree(out, ignore_errors=True)
    table(f"main job (5 AVM runs + LTM, report) on a {'10 Hz measured drive' if kind == 'drive' else 'GPX track'}",
          rows)


def bench_portfolio(tmp, scales, repeats):
    shapes = {1: (1, 5), 10: (10, 5), 100: (20, 25)}
    routes = portfolio_routes(tmp, max(shapes[s][0] for s in scales if s in shapes))
    rows, reruns = [], []
    for s in scales:
        if s not in shapes:
            continue
        n_routes, seeds = shapes[s]
        manifest = write_manifest(tmp, routes[:n_routes], seeds, f"p{s}")
        out = tmp / f"p{s}-out"
        runs = n_routes * 4 * seeds * 5
        t, m = median_of(repeats, [str(EXE), "portfolio", str(manifest), "--force"], cwd=tmp)
        summary = [l for l in LAST_STDERR[0].splitlines() if "failed or incomplete" in l]
        print(f"  {s}x: {summary[-1].strip() if summary else 'no summary line on stderr'}")
        rt, rm = median_of(repeats, [str(EXE), "portfolio", str(manifest)], cwd=tmp)
        rows.append((s, f"{runs:,} runs", t, m))
        reruns.append((s, rt, rm, t))
        shutil.rmtree(out, ignore_errors=True)
    table("portfolio with reports (4 random-stop profiles x seeds x 5 runs per route)", rows)
    for s, rt, rm, t in reruns:
        print(f"  {s:>4}x unchanged re-run: {rt:.3f} s ({rt / t:.3f} of the first run), peak {rm:.1f} MB")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--what", default="simulate,drive,gpx,portfolio")
    parser.add_argument("--scale", default="1,10,100")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--drive-rows", type=int, default=100_000)
    parser.add_argument("--gpx-points", type=int, default=20_000)
    parser.add_argument("--keep", help="generate into this folder and keep it")
    args = parser.parse_args()
    scales = [int(s) for s in args.scale.split(",")]
    build()
    tmp = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="r2r-scale-"))
    tmp.mkdir(parents=True, exist_ok=True)
    try:
        what = args.what.split(",")
        if "simulate" in what:
            bench_simulate(tmp, scales, args.repeats)
        if "drive" in what:
            bench_main_job(tmp, scales, args.repeats, "drive", args.drive_rows)
        if "gpx" in what:
            bench_main_job(tmp, scales, args.repeats, "gpx", args.gpx_points)
        if "portfolio" in what:
            bench_portfolio(tmp, scales, args.repeats)
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
