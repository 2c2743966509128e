"""python -m hsd.fleet drift: each fitted parameter's linear trend over
time per rig, from fleet.csv, and the rigs whose seals or oil age.

The trend of a parameter y over the log dates t (days since the rig's first
log) is the weighted least-squares line y = a + b t, each point weighted by
1 / KEY.std^2 (the calibration's own standard deviation). The slope's
standard deviation comes from those weights, scaled by the Birge ratio
sqrt(chi2 / (n - 2)) of the line when that is above 1, so that day-to-day
scatter beyond the stated uncertainties widens it rather than passing as a
trend. A rig is flagged when a watched parameter (leakage.*, friction.*,
fluid.bulk_modulus, fluid.air_fraction) has |b| / std(b) above z, where z
is 3 or, when higher, the two-sided Bonferroni bound for a 5 % family-wise
false-flag rate over the m (rig, watched parameter) tests:
z = Phi^-1(1 - 0.05 / (2 m)). Rigs with fewer than 3 dated calibrations
are not tested.
"""

import csv
import datetime
import math
import os
import statistics
import sys

WATCHED_PREFIXES = ("leakage.", "friction.")
WATCHED_KEYS = ("fluid.bulk_modulus", "fluid.air_fraction")
MIN_POINTS = 3
MIN_Z = 3.0
FAMILY_ALPHA = 0.05


def watched(key):
    return key.startswith(WATCHED_PREFIXES) or key in WATCHED_KEYS


def _float(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return float("nan")


def read_table(path):
    with open(path, newline="", encoding="utf-8") as f:
        r = csv.DictReader(f)
        return r.fieldnames, list(r)


def parameter_keys(header):
    return [c for c in header if c + ".std" in header]


def weighted_trend(t, y, s):
    """Slope b, its standard deviation, intercept a, the Birge ratio."""
    w = [1 / (si * si) for si in s]
    sw = sum(w)
    st = sum(wi * ti for wi, ti in zip(w, t)) / sw
    sy = sum(wi * yi for wi, yi in zip(w, y)) / sw
    stt = sum(wi * (ti - st) ** 2 for wi, ti in zip(w, t))
    b = sum(wi * (ti - st) * (yi - sy) for wi, ti, yi in zip(w, t, y)) / stt
    a = sy - b * st
    std_b = math.sqrt(1 / stt)
    chi2 = sum(wi * (yi - a - b * ti) ** 2 for wi, ti, yi in zip(w, t, y))
    birge = math.sqrt(chi2 / (len(t) - 2)) if len(t) > 2 else float("nan")
    if birge > 1:
        std_b *= birge
    return b, std_b, a, birge


def threshold(tests):
    if tests <= 0:
        return MIN_Z
    z = statistics.NormalDist().inv_cdf(1 - FAMILY_ALPHA / (2 * tests))
    return max(MIN_Z, z)


def trends(header, rows):
    """One dict per (rig, parameter) with at least MIN_POINTS points."""
    by_rig = {}
    for r in rows:
        if r.get("error"):
            continue
        by_rig.setdefault(r["rig"], []).append(r)
    out = []
    for rig, rs in by_rig.items():
        dates = [datetime.datetime.fromisoformat(r["date"]) for r in rs]
        first = min(dates)
        days = [(d - first).total_seconds() / 86400 for d in dates]
        for key in parameter_keys(header):
            pts = [(t, _float(r[key]), _float(r[key + ".std"]))
                   for t, r in zip(days, rs)]
            pts = [p for p in pts if math.isfinite(p[1])
                   and math.isfinite(p[2]) and p[2] > 0]
            if len(pts) < MIN_POINTS or len({p[0] for p in pts}) < 2:
                continue
            t, y, s = zip(*pts)
            b, std_b, a, birge = weighted_trend(t, y, s)
            mean = statistics.fmean(y)
            out.append({"rig": rig, "key": key, "points": len(pts),
                        "slope_per_day": b, "slope_std": std_b,
                        "z": abs(b) / std_b if std_b > 0 else float("inf"),
                        "intercept": a, "birge_ratio": birge,
                        "relative_slope_per_day":
                            b / mean if mean != 0 else float("nan"),
                        "watched": watched(key), "t": t, "y": y, "s": s})
    return out


def plot(rig, rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), 1, figsize=(6, 2.4 * len(rows)),
                             squeeze=False)
    for ax, r in zip(axes[:, 0], rows):
        ax.errorbar(r["t"], r["y"], yerr=[2 * s for s in r["s"]], fmt="o",
                    capsize=3, label="calibration, 95 % interval")
        t0, t1 = min(r["t"]), max(r["t"])
        ax.plot([t0, t1], [r["intercept"] + r["slope_per_day"] * t0,
                           r["intercept"] + r["slope_per_day"] * t1],
                label=f"trend, |slope|/std = {r['z']:.1f}")
        ax.set_ylabel(r["key"])
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("days since the first log")
    fig.suptitle(f"hsd fleet drift: {rig}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def drift(folder, stream=sys.stdout):
    """Writes drift.csv (and drift_RIG.png per flagged rig) into folder;
    returns (the trends, the flagged rigs, z)."""
    header, rows = read_table(os.path.join(folder, "fleet.csv"))
    ts = trends(header, rows)
    tests = sum(t["watched"] for t in ts)
    z = threshold(tests)
    for t in ts:
        t["flagged"] = t["watched"] and t["z"] > z
    fields = ["rig", "key", "points", "slope_per_day", "slope_std", "z",
              "relative_slope_per_day", "intercept", "birge_ratio", "watched",
              "flagged"]
    path = os.path.join(folder, "drift.csv")
    with open(path + ".tmp", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for t in ts:
            w.writerow([repr(t[k]) if isinstance(t[k], float) else t[k]
                        for k in fields])
    os.replace(path + ".tmp", path)
    flagged = sorted({t["rig"] for t in ts if t["flagged"]})
    print(f"hsd fleet drift: {tests} tests (rig x watched parameter); "
          f"flagged when |slope| / std(slope) > {z:.2f} (3, or the Bonferroni"
          f" bound for a {FAMILY_ALPHA:.0%} family-wise rate)", file=stream)
    for t in ts:
        if not t["watched"]:
            continue
        mark = "FLAGGED" if t["flagged"] else "ok"
        print(f"  {t['rig']:<16} {t['key']:<28} {t['slope_per_day']:+.4g}/day"
              f" +- {t['slope_std']:.2g} ({t['relative_slope_per_day']:+.2%}"
              f"/day), |slope|/std {t['z']:.1f}: {mark}", file=stream)
    for rig in flagged:
        png = os.path.join(folder, f"drift_{rig}.png")
        plot(rig, [t for t in ts if t["rig"] == rig and t["watched"]], png)
        print(f"hsd fleet drift: {rig} flagged; wrote {png}", file=stream)
    if not flagged:
        print("hsd fleet drift: no rig flagged", file=stream)
    return ts, flagged, z
