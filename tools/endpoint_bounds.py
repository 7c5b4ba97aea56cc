#!/usr/bin/env python3
"""What an endpoint estimate built from the meeting spheres can reach on the recorded reaches.

Reads the output folder of `handover run` (summary.csv, resolved_scenario.toml and
runs/<run>/ticks.csv of the predictive recorded runs) and prints, at 25, 50 and 75 % of each
reach, the error of two estimates that are given the *true* meeting sphere (an oracle the
predictor does not have):

- the sphere's center itself: its error is how far the person's hand stops from it;
- the tangent line of the sensed (fused) hand over the last 0.2 s, taken to the foot of the
  center on it, moved a fraction w toward the center (w = 0: the line alone, w = 1: the center),
  for a few fixed w and for the best w of each run chosen afterwards with the truth.

Median and per-test errors in mm. Usage: python3 tools/endpoint_bounds.py OUT_DIR
(numpy needed). This is an analysis of a run, not part of the program.
"""
import csv
import sys
import tomllib
from pathlib import Path

import numpy as np

FRACTIONS = (0.25, 0.5, 0.75)
WEIGHTS = (0.0, 0.3, 0.5, 1.0)
TANGENT_WINDOW_S = 0.2


def load(out: Path):
    scenario = tomllib.loads((out / "resolved_scenario.toml").read_text())
    centers = np.array([s["center_m"] for s in scenario["workspace"]["meeting_spheres"]])
    runs = []
    for r in csv.DictReader(open(out / "summary.csv")):
        if r["set"] != "recorded_predictive":
            continue
        rows = list(csv.DictReader(open(out / "runs" / r["run"] / "ticks.csv")))
        t = np.array([float(x["t_s"]) for x in rows])
        true = np.array([[float(x[f"hand_{a}_m"]) for a in "xyz"] for x in rows])
        fused = np.array(
            [[float(x[f"fused_hand_{a}_m"] or "nan") for a in "xyz"] for x in rows]
        )
        stop = float(r["hand_stop_time_s"])
        end = true[min(np.searchsorted(t, stop - 1e-9), len(t) - 1)]
        runs.append(dict(name=r["run"], test=r["test"], T=float(r["reach_duration_s"]),
                         onset=stop - float(r["reach_duration_s"]), t=t, fused=fused, end=end))
    return centers, runs


def tangent(t, p, k):
    idx = [i for i in range(np.searchsorted(t, t[k] - TANGENT_WINDOW_S), k + 1)
           if not np.isnan(p[i, 0])]
    a = np.vstack([t[idx] - t[idx].mean(), np.ones(len(idx))]).T
    v = np.linalg.lstsq(a, p[idx], rcond=None)[0][0]
    return v / np.linalg.norm(v)


def line_and_center(r, centers, f):
    """At fraction `f` of run `r`'s reach: the foot of the true sphere's center on the
    sensed hand's tangent line, the center, and the true endpoint."""
    k = np.searchsorted(r["t"], r["onset"] + f * r["T"] + 1e-9) - 1
    p = r["fused"][k]
    c = centers[np.linalg.norm(centers - r["end"], axis=1).argmin()]
    u = tangent(r["t"], r["fused"], k)
    return p + u * max(0.0, (c - p) @ u), c, r["end"]


def error_mm(foot, c, end, w):
    return 1000 * np.linalg.norm(foot + w * (c - foot) - end)


def main():
    centers, runs = load(Path(sys.argv[1]))
    print(f"{len(runs)} recorded predictive runs")
    for f in FRACTIONS:
        print(f"at {int(f * 100)} % of the reach:")
        at = [(r["test"], line_and_center(r, centers, f)) for r in runs]
        for w in WEIGHTS:
            errors = {}
            for test, (foot, c, end) in at:
                errors.setdefault(test, []).append(error_mm(foot, c, end, w))
            all_mm = np.concatenate([np.array(v) for v in errors.values()])
            label = {0.0: "line alone", 1.0: "true center"}.get(w, f"w = {w}")
            per = ", ".join(f"{k} {min(v):.0f}-{max(v):.0f}" for k, v in errors.items())
            print(f"  {label:12s} median {np.median(all_mm):6.1f} mm  ({per})")
        # The best w of each run, chosen afterwards with the truth (no rule can do this).
        best = [min(error_mm(foot, c, end, w) for w in np.linspace(0.0, 1.0, 101))
                for _, (foot, c, end) in at]
        print(f"  {'best w/run':12s} median {np.median(best):6.1f} mm  (chosen with the truth)")


if __name__ == "__main__":
    main()
