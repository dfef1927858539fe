#!/usr/bin/env python3
"""Generated road grid for the map benchmark (issue 33 item 9).

Writes OUT/grid.osm (a grid of COLS x ROWS nodes 100 m apart: residential rows and columns,
every 10th row a primary road with maxspeed 80 and a signal every 2 km, the middle row a motorway
with maxspeed 120) and OUT/route.gpx (a planned route of LENGTH_KM along the middle row, a point
every 250 m, 5 m off the road). Convert the map with `osmium cat OUT/grid.osm -o OUT/grid.osm.pbf`
and time `routes2report profile OUT/route.gpx --osm OUT/grid.osm.pbf --out OUT/p.csv`.

    python3 bench/map_grid.py OUT [COLS ROWS LENGTH_KM]   # default 5000 600 500: 3 million nodes
"""
import math
import os
import sys

out = sys.argv[1]
cols = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
rows = int(sys.argv[3]) if len(sys.argv) > 3 else 600
length_km = float(sys.argv[4]) if len(sys.argv) > 4 else 500.0
os.makedirs(out, exist_ok=True)
LAT0, LON0, STEP = 45.0, 5.0, 100.0
R = 6371008.8
dlat = math.degrees(STEP / R)
dlon = math.degrees(STEP / (R * math.cos(math.radians(LAT0))))
mid = rows // 2


def nid(r, c):
    return r * cols + c + 1


with open(os.path.join(out, "grid.osm"), "w") as f:
    f.write("<?xml version='1.0' encoding='UTF-8'?>\n<osm version='0.6' generator='map_grid.py'>\n")
    for r in range(rows):
        lat = LAT0 + (r - mid) * dlat
        for c in range(cols):
            signal = r % 10 == 0 and r != mid and c % 20 == 10
            tag = "><tag k='highway' v='traffic_signals'/></node>" if signal else "/>"
            f.write(f"<node id='{nid(r, c)}' lat='{lat:.7f}' lon='{LON0 + c * dlon:.7f}'{tag}\n")
    # Ways of at most PIECE + 1 nodes, as real maps split roads at junctions and tag changes.
    PIECE = 20
    way = 1

    def write_way(refs, tags):
        global way
        for start in range(0, len(refs) - 1, PIECE):
            f.write(f"<way id='{way}'>" + "".join(f"<nd ref='{n}'/>" for n in refs[start:start + PIECE + 1]) + tags + "</way>\n")
            way += 1

    for r in range(rows):
        kind, speed = ("motorway", "120") if r == mid else (("primary", "80") if r % 10 == 0 else ("residential", None))
        tags = f"<tag k='highway' v='{kind}'/>" + (f"<tag k='maxspeed' v='{speed}'/>" if speed else "")
        write_way([nid(r, c) for c in range(cols)], tags)
    for c in range(cols):
        write_way([nid(r, c) for r in range(rows) if r != mid], "<tag k='highway' v='residential'/>")
    f.write("</osm>\n")

with open(os.path.join(out, "route.gpx"), "w") as f:
    f.write("<?xml version='1.0'?>\n<gpx version='1.1' creator='map_grid.py' xmlns='http://www.topografix.com/GPX/1/1'><rte>\n")
    n = int(length_km * 1000 / 250)
    off = math.degrees(5.0 / R)
    for k in range(n + 1):
        f.write(f"<rtept lat='{LAT0 + off:.7f}' lon='{LON0 + (k * 250.0 / STEP) * dlon:.7f}'/>\n")
    f.write("</rte></gpx>\n")
print(f"{rows * cols} nodes, {way - 1} ways, route {length_km} km")
