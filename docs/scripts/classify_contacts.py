#!/usr/bin/env python3
"""Tables and failure maps of the generalisation benchmark (docs/generalization.md).

    classify_contacts.py [--wallflow BIN] OUT          # OUT as written by generalization.sh
    classify_contacts.py [--wallflow BIN] --baseline BENCH_DIR   # per-contact quantities

Reads every run's summary.json and trajectory.csv under OUT/2d/runs and
OUT/3d/runs, regenerates each 2D world's horizontal slice (`wallflow worlds`,
walls.csv) and classifies every 2D contact from the ground truth at that
moment (the definitions are in docs/generalization.md):

  obstacle      the nearest surface is a pillar or a free-standing wall
  reflex corner the nearest surface point is a convex wall corner (a wall end)
  inside corner two non-parallel walls meeting at a vertex within 2 m are both
                within 1.5 m of the vehicle, which lies in the wedge between
                them (the corner is concave as seen from the vehicle)
  textureless   the nearest wall point is textureless, or the mean valid
                fraction of the last 1 s is below 0.3
  frontal wall  the heading is within 30 deg of the nearest wall's normal
  other         none of these (e.g. grazing a plain textured wall)

(the first that applies). Prints Markdown tables; writes one SVG failure map
per 2D world with contacts into OUT/maps/. Standard library only.
"""
import csv
import glob
import json
import math
import os
import statistics
import subprocess
import sys

CLASSES = ["obstacle", "reflex corner", "inside corner", "textureless", "frontal wall", "other"]
COLOURS = {"obstacle": "#d62728", "reflex corner": "#ff7f0e", "inside corner": "#1f77b4",
           "textureless": "#9467bd", "frontal wall": "#2ca02c", "other": "#7f7f7f"}


def read_walls(wallflow, out, world):
    _, family, seed = world.split(":")
    d = os.path.join(out, "worlds", f"{family}-{seed}")
    if not os.path.exists(os.path.join(d, "walls.csv")):
        subprocess.run([wallflow, "worlds", "--family", family, "--seed", seed, "--out", d],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(d, "walls.csv")) as f:
        return [dict(a=(float(r["x0"]), float(r["y0"])), b=(float(r["x1"]), float(r["y1"])),
                     flat=r["textureless"] == "1", mesh=r["mesh"]) for r in csv.DictReader(f)]


def nearest_on(p, s):
    ax, ay = s["a"]
    bx, by = s["b"]
    dx, dy = bx - ax, by - ay
    l2 = dx * dx + dy * dy
    t = 0.0 if l2 == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / l2))
    q = (ax + t * dx, ay + t * dy)
    return math.hypot(q[0] - p[0], q[1] - p[1]), q, t


def unit(s):
    dx, dy = s["b"][0] - s["a"][0], s["b"][1] - s["a"][1]
    n = math.hypot(dx, dy)
    return (dx / n, dy / n) if n > 0 else (1.0, 0.0)


def corners(walls):
    """Vertices where two non-parallel segments of the slice meet."""
    ends = {}
    for i, s in enumerate(walls):
        for e in (s["a"], s["b"]):
            ends.setdefault((round(e[0], 3), round(e[1], 3)), []).append(i)
    out = []
    for v, ids in ends.items():
        if len(ids) >= 2:
            u, w = unit(walls[ids[0]]), unit(walls[ids[1]])
            if abs(u[0] * w[1] - u[1] * w[0]) > math.sin(math.radians(10)):
                out.append((v, ids))
    return out


def classify(p, yaw, valid_last, walls, corner_list):
    dist = [nearest_on(p, s) for s in walls]
    k = min(range(len(walls)), key=lambda i: dist[i][0])
    s, (_, q, t) = walls[k], dist[k]
    name = s["mesh"]
    if "pillar" in name or "freewall" in name:
        return "obstacle"
    near_corners = [(v, ids) for v, ids in corner_list if math.hypot(v[0] - p[0], v[1] - p[1]) < 2.0]
    for v, ids in near_corners:
        if math.hypot(v[0] - q[0], v[1] - q[1]) < 1e-3:
            return "reflex corner"
    for v, ids in near_corners:
        if all(dist[i][0] < 1.5 for i in ids[:2]) and in_wedge(p, v, walls[ids[0]], walls[ids[1]]):
            CORNER_ANGLES.append(corner_angle(v, walls[ids[0]], walls[ids[1]]))
            return "inside corner"
    if s["flat"] or (valid_last is not None and valid_last < 0.3):
        return "textureless"
    u = unit(s)
    h = (math.cos(yaw), math.sin(yaw))
    if abs(h[0] * u[1] - h[1] * u[0]) > math.cos(math.radians(30)):
        return "frontal wall"
    return "other"


CORNER_ANGLES = []


def away(v, w):
    """Unit vector from the vertex v along the wall w."""
    far = w["b"] if math.hypot(w["a"][0] - v[0], w["a"][1] - v[1]) < 1e-3 else w["a"]
    d = (far[0] - v[0], far[1] - v[1])
    n = math.hypot(*d)
    return (d[0] / n, d[1] / n)


def in_wedge(p, v, s, t):
    """p lies in the (< 180 deg) wedge between the walls s and t at v: an inside corner."""
    u, w = away(v, s), away(v, t)
    det = u[0] * w[1] - u[1] * w[0]
    d = (p[0] - v[0], p[1] - v[1])
    a = (d[0] * w[1] - d[1] * w[0]) / det
    b = (u[0] * d[1] - u[1] * d[0]) / det
    return a >= 0 and b >= 0


def corner_angle(v, s, t):
    """Angle (deg) between two walls at their common vertex v."""
    u, w = away(v, s), away(v, t)
    return math.degrees(math.acos(max(-1.0, min(1.0, u[0] * w[0] + u[1] * w[1]))))


def read_traj(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def f(x):
    try:
        return float(x)
    except ValueError:
        return float("nan")


def runs(out, dim):
    for d in sorted(glob.glob(os.path.join(out, dim, "runs", "*"))):
        sp = os.path.join(d, "summary.json")
        if os.path.exists(sp):
            with open(sp) as fh:
                yield d, json.load(fh)


def family_of(world):
    return world.split(":")[1] if world.startswith("gen:") else world


def svg_map(path, walls, contacts, title):
    xs = [c for s in walls for c in (s["a"][0], s["b"][0])]
    ys = [c for s in walls for c in (s["a"][1], s["b"][1])]
    x0, x1, y0, y1 = min(xs) - 1, max(xs) + 1, min(ys) - 1, max(ys) + 1
    sc = 600.0 / max(x1 - x0, y1 - y0)
    W, H = max(720.0, (x1 - x0) * sc), (y1 - y0) * sc + 60
    X = lambda x: (x - x0) * sc
    Y = lambda y: (y1 - y) * sc + 30
    o = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.0f}" height="{H:.0f}">',
         f'<rect width="100%" height="100%" fill="white"/>',
         f'<text x="4" y="18" font-size="13" font-family="sans-serif">{title}</text>']
    for s in walls:
        o.append(f'<line x1="{X(s["a"][0]):.1f}" y1="{Y(s["a"][1]):.1f}" x2="{X(s["b"][0]):.1f}" '
                 f'y2="{Y(s["b"][1]):.1f}" stroke="{"#ffa500" if s["flat"] else "#444"}" stroke-width="3"/>')
    for (x, y, cls, sensor) in contacts:
        if sensor == "ideal":
            o.append(f'<rect x="{X(x) - 4:.1f}" y="{Y(y) - 4:.1f}" width="8" height="8" fill="none" stroke="black"/>')
        else:
            o.append(f'<circle cx="{X(x):.1f}" cy="{Y(y):.1f}" r="4" fill="{COLOURS[cls]}"/>')
    lx = 4
    for c in CLASSES:
        o.append(f'<circle cx="{lx + 5}" cy="{H - 12}" r="4" fill="{COLOURS[c]}"/>'
                 f'<text x="{lx + 12}" y="{H - 8}" font-size="11" font-family="sans-serif">{c}</text>')
        lx += 12 + 7 * len(c) + 14
    o.append(f'<rect x="{lx}" y="{H - 16}" width="8" height="8" fill="none" stroke="black"/>'
             f'<text x="{lx + 12}" y="{H - 8}" font-size="11" font-family="sans-serif">ideal sensor</text>')
    o.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(o) + "\n")


def tables_2d(wallflow, out):
    groups, per_world = {}, {}
    for d, s in runs(out, "2d"):
        key = (family_of(s["world"]), s["sensor"])
        g = groups.setdefault(key, dict(n=0, hours=0.0, contacts=0, free=0, rms=[], valid=[], sps=[],
                                        cls={c: 0 for c in CLASSES}))
        g["n"] += 1
        g["hours"] += s["sim_time_s"] / 3600.0
        g["contacts"] += s["collisions"]
        g["free"] += s["collisions"] == 0
        g["rms"].append(s["rms_distance_error_m"])
        g["valid"].append(s["mean_valid_fraction"])
        g["sps"].append(s["steps_per_s"])
        if s["collisions"] == 0:
            continue
        walls = read_walls(wallflow, out, s["world"])
        cl = corners(walls)
        traj = read_traj(os.path.join(d, "trajectory.csv"))
        dt = f(traj[1]["t"]) - f(traj[0]["t"]) if len(traj) > 1 else 0.05
        for e in s["collision_events"]:
            i = min(len(traj) - 1, max(0, int(round(e["t_s"] / dt)) - 1))
            last = [f(r["valid_fraction"]) for r in traj[max(0, i - int(1.0 / dt)):i + 1]]
            n_angles = len(CORNER_ANGLES)
            c = classify((e["x"], e["y"]), f(traj[i]["yaw"]), statistics.mean(last) if last else None, walls, cl)
            g["cls"][c] += 1
            for a in CORNER_ANGLES[n_angles:]:
                b = "acute (< 80)" if a < 80 else "right (80-100)" if a <= 100 else "obtuse (> 100)"
                g.setdefault("angles", {}).setdefault(b, 0)
                g["angles"][b] += 1
            per_world.setdefault(s["world"], []).append((e["x"], e["y"], c, s["sensor"]))
    print("| family | sensor | flights | simulated h | contacts | contacts / h | contact-free flights | "
          "median RMS distance error (m) | mean valid fraction | median steps/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (fam, sensor), g in sorted(groups.items()):
        print(f"| {fam} | {sensor} | {g['n']} | {g['hours']:.2f} | {g['contacts']} | "
              f"{g['contacts'] / g['hours']:.0f} | {g['free']}/{g['n']} ({100.0 * g['free'] / g['n']:.0f} %) | "
              f"{statistics.median(g['rms']):.3f} | {statistics.mean(g['valid']):.2f} | "
              f"{statistics.median(g['sps']):.0f} |")
    print("\n| family | sensor | " + " | ".join(CLASSES) + " |")
    print("|---|---|" + "---|" * len(CLASSES))
    for (fam, sensor), g in sorted(groups.items()):
        tot = max(1, sum(g["cls"].values()))
        print(f"| {fam} | {sensor} | " + " | ".join(f"{g['cls'][c]} ({100.0 * g['cls'][c] / tot:.0f} %)" for c in CLASSES) + " |")
    bins = ["acute (< 80)", "right (80-100)", "obtuse (> 100)"]
    print("\n| family | sensor | inside-corner contacts at an acute corner (< 80 deg) | right (80-100) | obtuse (> 100) |")
    print("|---|---|---|---|---|")
    for (fam, sensor), g in sorted(groups.items()):
        a = g.get("angles", {})
        print(f"| {fam} | {sensor} | " + " | ".join(str(a.get(b, 0)) for b in bins) + " |")
    os.makedirs(os.path.join(out, "maps"), exist_ok=True)
    for world, contacts in per_world.items():
        _, fam, seed = world.split(":")
        nr = sum(1 for c in contacts if c[3] == "rendered")
        ni = len(contacts) - nr
        svg_map(os.path.join(out, "maps", f"{fam}-{seed}.svg"), read_walls(wallflow, out, world), contacts,
                f"{world}: {nr} rendered contacts (colour = class), {ni} ideal (squares), 5 min each")


def tables_3d(out):
    groups = {}
    for d, s in runs(out, "3d"):
        key = (family_of(s["world"]), s["sensor"])
        g = groups.setdefault(key, dict(n=0, free=0, t_contact=[], band=[], sps=[]))
        g["n"] += 1
        g["free"] += s["collisions"] == 0
        if s["collisions"] > 0:
            g["t_contact"].append(s["sim_time_s"])
        g["sps"].append(s["steps_per_s"])
        desired = s.get("config", {}).get("altitude_m", 1.0)
        traj = read_traj(os.path.join(d, "trajectory.csv"))
        alt = [f(r["altitude"]) for r in traj]
        alt = [a for a in alt if math.isfinite(a)]
        if alt:
            g["band"].append(sum(1 for a in alt if 0.5 * desired <= a <= 1.5 * desired) / len(alt))
    print("\n| family | sensor | flights | contact-free (2 min) | median time to contact (s) | "
          "median fraction of time at 0.5-1.5 x desired height | median steps/s |")
    print("|---|---|---|---|---|---|---|")
    for (fam, sensor), g in sorted(groups.items()):
        tc = f"{statistics.median(g['t_contact']):.0f}" if g["t_contact"] else "-"
        band = f"{statistics.median(g['band']):.2f}" if g["band"] else "-"
        print(f"| {fam} | {sensor} | {g['n']} | {g['free']}/{g['n']} ({100.0 * g['free'] / g['n']:.0f} %) | "
              f"{tc} | {band} | {statistics.median(g['sps']):.0f} |")


def flow_ahead_px(p, yaw, walls, speed, rate_hz=20.0, px_per_rad=360 / (2 * math.pi)):
    """True translational flow (px/frame at the default 360-px cylinder) at
    bearings 15-30 deg either side of the heading: v sin(a) / range(a)."""
    vals = []
    for a_deg in (-30, -25, -20, -15, 15, 20, 25, 30):
        a = yaw + math.radians(a_deg)
        d = (math.cos(a), math.sin(a))
        best = float("inf")
        for s in walls:
            ax, ay = s["a"]
            ex, ey = s["b"][0] - ax, s["b"][1] - ay
            den = d[0] * ey - d[1] * ex
            if abs(den) < 1e-12:
                continue
            r = ((ax - p[0]) * ey - (ay - p[1]) * ex) / den
            u = ((ax - p[0]) * d[1] - (ay - p[1]) * d[0]) / den
            if r > 0 and 0 <= u <= 1:
                best = min(best, r)
        vals.append(speed * abs(math.sin(math.radians(a_deg))) / best * px_per_rad / rate_hz)
    return statistics.median(vals)


def baseline(wallflow, bench):
    """Per rendered contact with no ideal contact within 2 m (same world):
    quantities of the last 1 s before it; the first 4 per world listed, all
    summarised per class."""
    ideal = {}
    for d, s in runs(bench, ""):
        if s["sensor"] == "ideal":
            ideal[s["world"]] = [(e["x"], e["y"]) for e in s["collision_events"]]
    print("| world | t (s) | class | mu / true v/d (median, last 1 s) | fitted minus true wall angle (deg, median) | "
          "valid fraction (mean) | true flow 15-30 deg off the heading, 1 s before (px/frame) |")
    print("|---|---|---|---|---|---|---|")
    rows, skipped = [], 0
    for d, s in runs(bench, ""):
        if s["sensor"] != "rendered" or s["collisions"] == 0:
            continue
        walls = read_walls(wallflow, bench, s["world"])
        cl = corners(walls)
        traj = read_traj(os.path.join(d, "trajectory.csv"))
        dt = f(traj[1]["t"]) - f(traj[0]["t"])
        speed = s.get("config", {}).get("speed_m_per_s", 0.5)
        listed = 0
        for e in s["collision_events"]:
            if any(math.hypot(e["x"] - x, e["y"] - y) < 2.0 for x, y in ideal.get(s["world"], [])):
                skipped += 1
                continue
            i = min(len(traj) - 1, max(0, int(round(e["t_s"] / dt)) - 1))
            w = traj[max(0, i - int(1.0 / dt)):i + 1]
            ratio = [f(r["mu"]) / f(r["mu_true"]) for r in w if f(r["mu_true"]) > 0]
            dth = [math.degrees((f(r["theta_fit"]) - f(r["theta_true"]) + math.pi) % (2 * math.pi) - math.pi)
                   for r in w if math.isfinite(f(r["theta_fit"])) and math.isfinite(f(r["theta_true"]))]
            valid = statistics.mean(f(r["valid_fraction"]) for r in w)
            c = classify((e["x"], e["y"]), f(traj[i]["yaw"]), valid, walls, cl)
            j = max(0, i - int(1.0 / dt))
            fa = flow_ahead_px((f(traj[j]["x"]), f(traj[j]["y"])), f(traj[j]["yaw"]), walls, speed)
            r = dict(cls=c, ratio=statistics.median(ratio) if ratio else float("nan"),
                     dth=statistics.median(dth) if dth else float("nan"), valid=valid, flow=fa)
            rows.append(r)
            if listed < 4:
                listed += 1
                print(f"| {s['world']} | {e['t_s']:.1f} | {c} | {r['ratio']:.2f} | {r['dth']:+.0f} | "
                      f"{valid:.2f} | {fa:.2f} |")
    print(f"\n{len(rows)} rendered contacts with no ideal contact within 2 m ({skipped} others left out).\n")
    print("| sensor | whole flights: median mu / true v/d (16th-84th percentile) | median valid fraction |")
    print("|---|---|---|")
    for sensor in ("ideal", "rendered"):
        ratio, valid = [], []
        for d, s in runs(bench, ""):
            if s["sensor"] != sensor:
                continue
            for r in read_traj(os.path.join(d, "trajectory.csv")):
                if f(r["mu_true"]) > 0 and math.isfinite(f(r["mu"])):
                    ratio.append(f(r["mu"]) / f(r["mu_true"]))
                valid.append(f(r["valid_fraction"]))
        ratio.sort()
        if ratio:
            q = lambda p: ratio[min(len(ratio) - 1, int(p * len(ratio)))]
            print(f"| {sensor} | {q(0.5):.2f} ({q(0.16):.2f}-{q(0.84):.2f}) | {statistics.median(valid):.2f} |")
    print()
    print("| class | contacts | median mu / true v/d | median abs(fitted - true wall angle) (deg) | "
          "median valid fraction | median true flow ahead (px/frame) |")
    print("|---|---|---|---|---|---|")
    for c in CLASSES + ["all"]:
        g = [r for r in rows if c == "all" or r["cls"] == c]
        if not g:
            continue
        med = lambda k: statistics.median([r[k] for r in g if math.isfinite(r[k])] or [float("nan")])
        print(f"| {c} | {len(g)} | {med('ratio'):.2f} | "
              f"{statistics.median([abs(r['dth']) for r in g if math.isfinite(r['dth'])] or [float('nan')]):.0f} | "
              f"{med('valid'):.2f} | {med('flow'):.2f} |")


def main(argv):
    wallflow = "build/bin/wallflow"
    if argv[:1] == ["--wallflow"]:
        wallflow, argv = argv[1], argv[2:]
    if argv[:1] == ["--baseline"]:
        baseline(wallflow, argv[1])
        return
    out = argv[0]
    tables_2d(wallflow, out)
    tables_3d(out)


if __name__ == "__main__":
    main(sys.argv[1:])
