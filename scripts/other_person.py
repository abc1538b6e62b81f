#!/usr/bin/env python3
"""A recorded arm as another person would have made it: a check of mimic's
body normalisation (`mimic-learner fit --body-frame ... --body-scale`).

Reads a chains CSV (`demo,t,joint,x,y,z`, e.g. the output of
`mimic-learner segment` with --joints L_shoulder,R_shoulder,R_elbow,R_wrist)
and writes the same movements with a different body and a different camera:

- segment lengths: the upper arm (shoulder -> elbow) times --upper, the
  forearm (elbow -> wrist) times --forearm, the shoulders' distance times
  --upper, each link scaled along its own direction (the link directions, and
  so the movement's shape in degrees, are unchanged);
- the person turned by --turn degrees about the vertical (--up) through the
  right shoulder, the camera tilted by --tilt degrees about its x axis, and the
  person moved by --shift X,Y,Z.

Standard library only. Every line it writes starts with the comment lines of
the input and one line that says what was done.
"""

import argparse
import csv
import math
import sys


def rotation(axis, angle):
    """The rotation matrix of `angle` radians about unit vector `axis`."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    C = 1 - c
    return [
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ]


def apply(m, v):
    return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)]


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def add(a, b):
    return [a[i] + b[i] for i in range(3)]


def scale(a, k):
    return [k * x for x in a]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--demos", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--upper", type=float, default=1.15)
    p.add_argument("--forearm", type=float, default=0.92)
    p.add_argument("--turn", type=float, default=35.0)
    p.add_argument("--tilt", type=float, default=10.0)
    p.add_argument("--shift", default="0.2,0.05,0.3")
    p.add_argument("--up", default="0,-1,0")
    p.add_argument("--side", default="R", help="the arm: R or L (joint prefix)")
    a = p.parse_args()
    up = [float(v) for v in a.up.split(",")]
    n = math.sqrt(sum(v * v for v in up))
    up = [v / n for v in up]
    shift = [float(v) for v in a.shift.split(",")]
    turn = rotation(up, math.radians(a.turn))
    tilt = rotation([1.0, 0.0, 0.0], math.radians(a.tilt))
    s, other = a.side, ("L" if a.side == "R" else "R")
    comments, rows = [], []
    with open(a.demos) as f:
        lines = [l for l in f]
    comments = [l.rstrip("\n") for l in lines if l.startswith("#")]
    data = [l for l in lines if not l.startswith("#")]
    reader = csv.DictReader(data)
    frames = {}
    order = []
    for r in reader:
        key = (r["demo"], r["t"])
        if key not in frames:
            frames[key] = {}
            order.append(key)
        frames[key][r["joint"]] = [float(r["x"]), float(r["y"]), float(r["z"])]
    out = sys.stdout if a.out == "-" else open(a.out, "w")
    for c in comments:
        out.write(c + "\n")
    out.write(
        f"# other_person.py: upper arm x{a.upper}, forearm x{a.forearm}, turned {a.turn} deg about {a.up}, camera tilted {a.tilt} deg, moved {a.shift}\n"
    )
    out.write("demo,t,joint,x,y,z\n")
    for key in order:
        j = frames[key]
        sh, el, wr = j[f"{s}_shoulder"], j[f"{s}_elbow"], j[f"{s}_wrist"]
        new = {f"{s}_shoulder": sh}
        new[f"{s}_elbow"] = add(sh, scale(sub(el, sh), a.upper))
        new[f"{s}_wrist"] = add(new[f"{s}_elbow"], scale(sub(wr, el), a.forearm))
        if f"{other}_shoulder" in j:
            new[f"{other}_shoulder"] = add(sh, scale(sub(j[f"{other}_shoulder"], sh), a.upper))
        for name in j:
            if name not in new:
                continue
            q = add(apply(tilt, add(apply(turn, sub(new[name], sh)), sh)), shift)
            out.write(f"{key[0]},{key[1]},{name},{q[0]!r},{q[1]!r},{q[2]!r}\n")
    if out is not sys.stdout:
        out.close()


if __name__ == "__main__":
    main()
