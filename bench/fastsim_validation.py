#!/usr/bin/env python3
"""Peer check for `routes2report validate`: NREL FASTSim 3 on the same Argonne D3 speed traces.

For every `<id>_<cycle>_test_data.txt` in the D3 folder, the measured dyno speed (t >= 0, the
same trace the AVM gets) becomes a FASTSim cycle, FASTSim's closest built-in BEV drives it
(default: its 2016 Nissan Leaf 30 kWh, untuned: FASTSim's own mass, road load, efficiencies and
250 W auxiliary load), and the battery's electrical output energy (FASTSim's
`energy_out_electrical`, the DC energy at the battery terminals, net of regeneration) is
written per test:

    test,cycle,fastsim_wh,fastsim_distance_km,fastsim_vehicle,fastsim_version

`routes2report validate --d3 DIR --fastsim FILE.csv` divides `fastsim_wh` by the measured
dyno distance, like its own columns, and puts it beside the AVM.

Install the peer with `pip install fastsim` (not a dependency of routes2report; nothing of
FASTSim is shipped here). Without it this script says so and exits 3, and the page's FASTSim
column says "not available".

Usage: python3 bench/fastsim_validation.py [--d3 DIR] [--out FILE.csv] [--vehicle RESOURCE]
"""

import argparse
import csv
import os
import sys

MPS_PER = {"mph": 0.44704, "km/h": 1 / 3.6, "kph": 1 / 3.6, "m/s": 1.0}


def split_header(raw):
    name, _, unit = raw.strip().partition("[")
    return name.strip().lower(), unit.rstrip("]").strip().lower()


def find(headers, match, prefer):
    hits = [k for k, (name, _) in enumerate(headers) if match(name)]
    for k in hits:
        if prefer(headers[k][0]):
            return k
    return hits[0] if hits else None


def read_d3(path):
    """Time (s) and speed (m/s) for t >= 0, columns found by name as in src/validate/d3.rs."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split("\t")
        headers = [split_header(h) for h in header]
        t_col = find(headers, lambda n: n.startswith("time"), lambda n: True)
        v_col = find(headers, lambda n: "speed" in n or "spd" in n, lambda n: "dyno" in n)
        if t_col is None or v_col is None:
            raise ValueError(f"{path}: line 1: expected time and speed columns, found {header}")
        factor = MPS_PER.get(headers[v_col][1])
        if factor is None:
            raise ValueError(f"{path}: line 1: speed unit [{headers[v_col][1]}] not one of mph, km/h, m/s")
        time_s, speed_mps = [], []
        for line_no, line in enumerate(f, start=2):
            if not line.strip():
                continue
            fields = line.split("\t")
            t = float(fields[t_col])
            if t < 0:
                continue
            time_s.append(t + 0.0)  # -0.000 -> 0.0
            speed_mps.append(max(0.0, float(fields[v_col]) * factor))
    t0 = time_s[0]
    return [t - t0 for t in time_s], speed_mps


def id_and_cycle(file_name):
    stem = file_name.rsplit(".", 1)[0]
    body = stem.lower().removesuffix("_test_data")
    test_id, _, token = body.partition("_")
    labels = {"udds": "UDDS", "hwy": "HWFET", "hwfet": "HWFET", "jc08": "JC08", "nedc": "NEDC", "us06": "US06"}
    return stem[: len(test_id)], labels.get(token, token.upper() or "unknown")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--d3", default=os.path.join("..", "shared", "reference", "measured", "anl_d3", "2013_nissan_leaf"))
    parser.add_argument("--out", default=os.path.join("reports", "validation", "fastsim.csv"))
    parser.add_argument("--vehicle", default="2016 Nissan Leaf 30 kWh thrml.yaml", help="FASTSim vehicle resource")
    args = parser.parse_args()

    try:
        import fastsim as fsim
    except ImportError:
        print("fastsim_validation: FASTSim is not installed (pip install fastsim): no results written", file=sys.stderr)
        return 3

    files = sorted(f for f in os.listdir(args.d3) if f.lower().endswith("_test_data.txt"))
    if not files:
        print(f"fastsim_validation: {args.d3}: no <id>_<cycle>_test_data.txt files", file=sys.stderr)
        return 2
    rows = []
    for name in files:
        test_id, cycle = id_and_cycle(name)
        time_s, speed_mps = read_d3(os.path.join(args.d3, name))
        try:
            cyc = fsim.Cycle.from_dict({"time_seconds": time_s, "speed_meters_per_second": speed_mps}, skip_init=False)
            veh = fsim.Vehicle.from_resource(args.vehicle)
            sd = fsim.SimDrive(veh, cyc)
            sd.walk()
        except Exception as err:  # FASTSim raises its own Rust-side errors (e.g. a missed trace)
            print(f"fastsim_validation: {name}: FASTSim failed, test left out: {str(err).splitlines()[0]}", file=sys.stderr)
            continue
        state = sd.to_dict()["veh"]
        res = state["pt_type"]["BEV"]["res"]["state"]
        wh = res["energy_out_electrical_joules"] / 3600.0
        km = state["state"]["dist_meters"] / 1000.0
        rows.append([test_id, cycle, f"{wh:.2f}", f"{km:.4f}", state["name"], fsim.__version__])
        print(f"{test_id} {cycle:6} {wh:8.1f} Wh {km:7.3f} km {wh / km:6.1f} Wh/km (own distance)")
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    tmp = args.out + ".tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["test", "cycle", "fastsim_wh", "fastsim_distance_km", "fastsim_vehicle", "fastsim_version"])
        writer.writerows(rows)
    os.replace(tmp, args.out)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
