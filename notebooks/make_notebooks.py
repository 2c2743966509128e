#!/usr/bin/python3
"""Writes the notebooks of this folder from the cells below.

The notebooks are generated so that their source stays reviewable as plain
Python; run `/usr/bin/python3 notebooks/make_notebooks.py` after editing.
"""
import os

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = os.path.dirname(os.path.abspath(__file__))

COMMON = '''\
import os, sys
import numpy as np
import pandas as pd
ROOT = os.path.abspath(os.path.join(os.getcwd(), "..")) if os.path.basename(os.getcwd()) == "notebooks" else os.getcwd()
OUT = os.environ.get("HSD_NOTEBOOK_OUT", os.path.join(ROOT, "out", "notebooks"))
os.makedirs(OUT, exist_ok=True)
sys.path.insert(0, os.path.join(ROOT, "tools"))
# The module of PYTHONPATH (CTest names the build's), else build/python.
sys.path.append(os.path.join(ROOT, "build", "python"))
import hsd
import plot
'''

FIGURE2 = [
    new_markdown_cell(
        "# Fig. 2 of Woś & Dindorf: dynamic characteristics at 100 kg\n\n"
        "The nominal drive (`datasets/nominal.toml`, docs/model.md section 3) under a "
        "±1.5 V square coil voltage starting at 0.05 s (the paper does not give its "
        "input; this one shows both valve directions). `hsd.simulate` (the library "
        "of `hsd simulate`) integrates the 6-state model with CVODES on the voltage "
        "held between the 1 kHz samples; this notebook draws the seven "
        "characteristics of the paper's Fig. 2 and checks two numbers against hand "
        "calculations."),
    new_code_cell(COMMON),
    new_code_cell(
        '# The square wave of hsd simulate --signal square:amplitude=1.5,frequency=1,start=0.05:\n'
        '# 0 V before start, then +1.5 V and -1.5 V for half a period each.\n'
        't = np.arange(1001) / 1000.0\n'
        'half = np.floor(np.round((t - 0.05) / 0.5, 9))\n'
        'u = np.where(t < 0.05, 0.0, np.where(half % 2 == 0, 1.5, -1.5))\n'
        'd = pd.DataFrame(hsd.simulate(os.path.join(ROOT, "datasets", "nominal.toml"), t, u))\n'
        'sim_csv = os.path.join(OUT, "figure2.csv")\n'
        'd.to_csv(sim_csv, index=False)\n'
        'd.describe().T[["min", "max"]]'),
    new_code_cell(
        'png = os.path.join(OUT, "figure2.png")\n'
        'plot.figure2(sim_csv, png)\n'
        'from IPython.display import Image\n'
        'Image(png)'),
    new_markdown_cell(
        "## Checks\n\nSteady extension velocity: with the spool at "
        "`x_s = 0.3 K_e u / c_s = 0.15 mm`, the orifice flow "
        "`K_q x_s sqrt(p_s - p1)` into chamber 1 must equal `A1 v_p` (leakage "
        "is five orders smaller)."),
    new_code_cell(
        'Kq = 0.6 * np.pi * 6e-3 * np.sqrt(2 / 900)\n'
        'A1 = 1.256e-3\n'
        'seg = d[(d.t > 0.4) & (d.t < 0.55)]\n'
        'xs, p1, v = seg.x_s.mean(), seg.p1.mean(), seg.v_p.mean()\n'
        'v_orifice = Kq * xs * np.sqrt(8e6 - p1) / A1\n'
        'print(f"x_s = {xs*1e3:.4f} mm (expected 0.1500), v_p = {v:.5f} m/s, orifice balance {v_orifice:.5f} m/s")\n'
        'assert abs(xs - 0.15e-3) < 1e-7\n'
        'assert abs(v - v_orifice) / v_orifice < 0.005'),
]

IDENTIFICATION = [
    new_markdown_cell(
        "# Identification walkthrough: from a rig log to a calibrated model\n\n"
        "`datasets/rig_a/train.csv` is a 39 s log of a worn rig, emulated by "
        "`hsd generate` from `datasets/rig_a/truth.toml` (sensor noise, "
        "quantisation, a 1 kHz sampler). We pretend not to know the truth, fit "
        "the default free set of docs/model.md section 5 with `hsd.identify` (the "
        "library of `hsd identify`, the same options) from the nominal parameters, "
        "look at what the fit says about itself (residuals, intervals, "
        "correlations), and then check it against the truth and on the held-out "
        "`validate.csv` with `hsd.compare`."),
    new_code_cell(COMMON),
    new_markdown_cell(
        "## 1. The log\n\nThe columns are SI (`t` s, `u` V, `x_p` m, `p1`, `p2` "
        "Pa, plus the load force). A real rig's log in mm and bar would be read "
        "with `--column x_p=pos:mm --column p1=pA:bar ...`."),
    new_code_cell(
        'train = os.path.join(ROOT, "datasets", "rig_a", "train.csv")\n'
        'validate = os.path.join(ROOT, "datasets", "rig_a", "validate.csv")\n'
        'nominal = os.path.join(ROOT, "datasets", "nominal.toml")\n'
        'truth_file = os.path.join(ROOT, "datasets", "rig_a", "truth.toml")\n'
        'log = pd.read_csv(train, comment="#")\n'
        'print(len(log), "samples over", log.t.iloc[-1] - log.t.iloc[0], "s")\n'
        'log.describe().T[["min", "max"]]'),
    new_code_cell(
        'import matplotlib.pyplot as plt\n'
        'fig, ax = plt.subplots(3, 1, figsize=(10, 6), sharex=True)\n'
        'ax[0].plot(log.t, log.u, lw=0.6); ax[0].set_ylabel("u [V]")\n'
        'ax[1].plot(log.t, log.x_p * 1e3, lw=0.8); ax[1].set_ylabel("x_p [mm]")\n'
        'ax[2].plot(log.t, log.p1 * 1e-5, lw=0.5, label="p1")\n'
        'ax[2].plot(log.t, log.p2 * 1e-5, lw=0.5, label="p2"); ax[2].set_ylabel("[bar]")\n'
        'ax[2].legend(); ax[2].set_xlabel("t [s]")\n'
        'for a in ax: a.grid(alpha=0.3)\n'
        'fig.tight_layout()'),
    new_markdown_cell(
        "The excitation is deliberate: holds with the valve nearly closed (the "
        "leakages and the bulk modulus show in how the pressures relax), slow "
        "triangles (viscous and Coulomb friction at constant velocity), load "
        "steps in holds (bulk modulus through the pressure jump), a multisine and "
        "an APRBS (the dynamics), and slow reversals (the Stribeck curve).\n\n"
        "## 2. Identify\n\nMultiple shooting over 0.1 s segments, each residual "
        "divided by its channel's noise level (estimated from the data), the "
        "Jacobian from CVODES forward sensitivities."),
    new_code_cell(
        'fit = hsd.identify(nominal, train, threads=2)\n'
        'cal = os.path.join(OUT, "calibrated.toml")\n'
        'with open(cal, "w") as f:\n'
        '    f.write(fit["toml"])  # the file hsd identify --out writes\n'
        'report = fit["report"]  # hsd identify --report\'s JSON as a dict\n'
        'print(report["termination"], "after", report["iterations"], "iterations,",\n'
        '      f"{report[\'wall_time_s\']:.1f} s, reduced chi2 {report[\'reduced_chi2\']:.3f}")\n'
        'for w in report["warnings"]:\n'
        '    print("warning:", w)'),
    new_markdown_cell(
        "## 3. Estimates and their intervals\n\nThe truth is only known because "
        "this rig is emulated; on a real rig the 95 % interval is what you have. "
        "A reduced chi-square near 1 says the residuals are as large as the noise "
        "explains, so the intervals are not stretched."),
    new_code_cell(
        '# Every key of the truth, those the file leaves out at their defaults\n'
        '# (the pressure-sensor offsets are 0 on this rig).\n'
        'truth = hsd.load_params(truth_file)\n'
        'rows = []\n'
        'for p in report["parameters"]:\n'
        '    t = truth[p["key"]]\n'
        '    rows.append(dict(key=p["key"], unit=p["unit"], start=p["start"], estimate=p["estimate"],\n'
        '                     std=p["std"], lower95=p["lower95"], upper95=p["upper95"], truth=t,\n'
        '                     error_pct=100 * (p["estimate"] - t) / t if t != 0 else np.nan,\n'
        '                     z=(p["estimate"] - t) / p["std"]))\n'
        'est = pd.DataFrame(rows).set_index("key")\n'
        'est'),
    new_code_cell(
        '# The fit recovers every parameter of the worn rig to a few per cent\n'
        '# (measured: well under 1 %) from a start up to 4x off, and finds the\n'
        '# offsets that are 0 within 3 std of 0.\n'
        'assert report["termination"] == "converged"\n'
        'assert (est.error_pct.dropna().abs() < 5).all(), est.error_pct\n'
        'assert (est[est.truth == 0].z.abs() < 3).all(), est.z\n'
        'assert 0.8 < report["reduced_chi2"] < 1.25, report["reduced_chi2"]'),
    new_markdown_cell(
        "## 4. Correlations\n\nLarge |correlation| means the log cannot tell two "
        "parameters apart (hsd warns above 0.95 and says what excitation would "
        "help). Coulomb friction, stiction and the Stribeck velocity share the "
        "low-velocity part of the friction curve, so they correlate most."),
    new_code_cell(
        'C = np.array([[np.nan if v is None else v for v in row] for row in report["correlation"]["matrix"]])\n'
        'keys = [k.split(".")[1] for k in report["correlation"]["keys"]]\n'
        'fig, ax = plt.subplots(figsize=(6.5, 5.5))\n'
        'im = ax.imshow(C, vmin=-1, vmax=1, cmap="RdBu_r")\n'
        'ax.set_xticks(range(len(keys))); ax.set_xticklabels(keys, rotation=60, ha="right")\n'
        'ax.set_yticks(range(len(keys))); ax.set_yticklabels(keys)\n'
        'for i in range(len(keys)):\n'
        '    for j in range(len(keys)):\n'
        '        ax.text(j, i, f"{C[i, j]:.2f}", ha="center", va="center", fontsize=7)\n'
        'fig.colorbar(im); ax.set_title("correlation of the estimates"); fig.tight_layout()\n'
        'off = np.abs(C - np.eye(len(keys)))\n'
        'print("largest |correlation| off the diagonal:", np.nanmax(off))'),
    new_markdown_cell(
        "## 5. Residuals\n\nPer channel: the noise level used, and the residual "
        "RMS at the estimate. A residual RMS near the noise level means the model "
        "explains everything but the noise."),
    new_code_cell(
        'ch = pd.DataFrame(report["channels"]).set_index("channel")\n'
        'ch["rms_over_sigma"] = ch.rms / ch.sigma\n'
        'print(ch[["unit", "sigma", "sigma_estimated", "rms", "rms_over_sigma", "fit_percent"]])\n'
        'assert (ch.rms_over_sigma < 1.2).all()'),
    new_markdown_cell(
        "## 6. Held-out validation: `hsd.compare`\n\nBoth parameter sets are "
        "simulated on the validation log's `u`. The free run starts once from the "
        "first sample; on a closed-loop log the integrating cylinder drifts, so "
        "the shooting-segment fit (each 0.1 s piece restarted from the data) is "
        "the meaningful one for `x_p`."),
    new_code_cell(
        'cmp = hsd.compare(validate, [nominal, cal])\n'
        'print(cmp["table"])'),
    new_code_cell(
        '# The fit % again, computed here from the traces with numpy: the MATLAB\n'
        '# compare definition 100 (1 - ||y - y_hat|| / ||y - mean(y)||).\n'
        'measured = pd.read_csv(validate, comment="#")\n'
        'tr = pd.DataFrame({"t": cmp["t"]})\n'
        'for c in ["x_p", "p1", "p2"]:\n'
        '    tr[c] = np.interp(tr.t, measured.t, measured[c])\n'
        '    for i, pred in enumerate(cmp["predicted"], start=1):\n'
        '        tr[f"{c}_segments_{i}"] = pred["segments"][c]\n'
        'def fit(y, yhat):\n'
        '    return 100 * (1 - np.linalg.norm(y - yhat) / np.linalg.norm(y - y.mean()))\n'
        'table = pd.DataFrame({s: {c: fit(tr[c], tr[f"{c}_segments_{i}"]) for c in ["x_p", "p1", "p2"]}\n'
        '                      for i, s in [(1, "nominal"), (2, "calibrated")]})\n'
        'print(table.round(2))\n'
        'assert (table.calibrated > table.nominal).all()\n'
        'assert table.calibrated.min() > 95'),
    new_code_cell(
        'w = (tr.t > 12.0) & (tr.t < 13.0)\n'
        'fig, ax = plt.subplots(2, 1, figsize=(10, 5), sharex=True)\n'
        'for a, c, s, u in [(ax[0], "x_p", 1e3, "mm"), (ax[1], "p1", 1e-5, "bar")]:\n'
        '    a.plot(tr.t[w], tr[c][w] * s, color="0.2", lw=0.7, label="measured")\n'
        '    a.plot(tr.t[w], tr[f"{c}_segments_1"][w] * s, lw=0.9, label="nominal")\n'
        '    a.plot(tr.t[w], tr[f"{c}_segments_2"][w] * s, lw=0.9, label="calibrated")\n'
        '    a.set_ylabel(f"{c} [{u}]"); a.grid(alpha=0.3)\n'
        'ax[0].legend(); ax[1].set_xlabel("t [s]"); fig.tight_layout()'),
    new_markdown_cell(
        "On your own rig: record the same kinds of excitation (holds, slow "
        "constant-velocity strokes both ways, load steps, a broadband part), "
        "at least a few tens of seconds, and keep a separate log for validation. "
        "`hsd calibrate` runs all of the above, plus tuning and verification, in "
        "one command."),
]

TUNING = [
    new_markdown_cell(
        "# Tuning and re-verification: identified against nominal on the true plant\n\n"
        "The linearising controller of docs/model.md section 4 cancels the drive's "
        "nonlinearities with its *model* of the drive. Tuned on the nominal "
        "parameters it meets its requirements on the nominal model; the question "
        "is what it does on the real (here: emulated) rig, and whether tuning on "
        "an identified model does better. We identify rig_a, tune on both "
        "models with `hsd.tune`, and run both designs on the true plant with "
        "`hsd.verify` (the libraries of `hsd tune` and `hsd verify`, the same "
        "options)."),
    new_code_cell(COMMON),
    new_code_cell(
        'import tomllib\n'
        'import matplotlib.pyplot as plt\n'
        'nominal = os.path.join(ROOT, "datasets", "nominal.toml")\n'
        'truth = os.path.join(ROOT, "datasets", "rig_a", "truth.toml")\n'
        'train = os.path.join(ROOT, "datasets", "rig_a", "train.csv")\n'
        'cal = os.path.join(OUT, "tuning_calibrated.toml")\n'
        'with open(cal, "w") as f:\n'
        '    f.write(hsd.identify(nominal, train, threads=2)["toml"])\n'
        'print("identified:", cal)'),
    new_markdown_cell(
        "## 1. Tune on each model\n\nNLopt: a global DIRECT-L stage, then "
        "BOBYQA from its best point. The cost is the worst case over the design "
        "masses (20, 100 and 125 kg) of the ITAE of a 50 mm step up and back, with "
        "penalties for missed requirements (overshoot 5 %, 2 % settling 0.25 s, "
        "steady-state error 0.5 mm)."),
    new_code_cell(
        'gains = {}\n'
        'for label, model in [("nominal", nominal), ("calibrated", cal)]:\n'
        '    path = os.path.join(OUT, f"gains_{label}.toml")\n'
        '    r = hsd.tune(model, out=path)\n'
        '    print(label, "model:\\n" + r["summary"] + "\\n" + "\\n".join(r["designs"]))\n'
        '    gains[label] = path\n'
        'pd.DataFrame({k: tomllib.load(open(v, "rb"))["controller"] for k, v in gains.items()})'),
    new_markdown_cell(
        "## 2. Verify both designs on the true plant\n\nEach design is the "
        "controller built on its own model with the gains tuned on it; the plant "
        "is the truth of rig_a, at each design mass."),
    new_code_cell(
        'runs = {}\n'
        'rows = []\n'
        'for label, model in [("nominal", nominal), ("calibrated", cal)]:\n'
        '    for mass in [20, 100, 125]:\n'
        '        run = hsd.verify(truth, model=model, gains=gains[label], mass=mass)\n'
        '        runs[label, mass] = run\n'
        '        fig, steps = run["figures"], run["figures"]["steps"]\n'
        '        rows.append(dict(design=label, mass=mass, itae=fig["itae"],\n'
        '                         overshoot=max(s["overshoot"] for s in steps),\n'
        '                         settling=max(s["settling_time"] or np.inf for s in steps),\n'
        '                         ss_error_mm=1e3 * max(abs(s["steady_state_error"]) for s in steps)))\n'
        'print("reference:", runs["nominal", 100]["reference"])\n'
        'fig_table = pd.DataFrame(rows).set_index(["design", "mass"])\n'
        'fig_table'),
    new_code_cell(
        '# The design tuned on the identified model tracks the true plant better\n'
        '# in the worst case over the masses: its model knows the worn rig\'s\n'
        '# friction, so the controller compensates the right force and the\n'
        '# steady-state error shrinks.\n'
        'worst = fig_table.groupby(level="design").max()\n'
        'print(worst)\n'
        'assert worst.loc["calibrated", "itae"] < worst.loc["nominal", "itae"]\n'
        'assert worst.loc["calibrated", "ss_error_mm"] < worst.loc["nominal", "ss_error_mm"]'),
    new_code_cell(
        'fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)\n'
        'for label in ["nominal", "calibrated"]:\n'
        '    d = pd.DataFrame({k: v for k, v in runs[label, 100].items() if k in ("t", "x_ref", "x_p")})\n'
        '    if label == "nominal":\n'
        '        ax[0].plot(d.t, d.x_ref * 1e3, "k--", lw=1, label="reference")\n'
        '    ax[0].plot(d.t, d.x_p * 1e3, label=f"{label} design")\n'
        '    ax[1].plot(d.t, (d.x_p - d.x_ref) * 1e3, label=label)\n'
        'ax[0].set_ylabel("x_p [mm]"); ax[0].legend(); ax[0].set_title("true plant, 100 kg")\n'
        'ax[1].set_ylim(-2, 2); ax[1].set_ylabel("x_p - x_ref [mm]"); ax[1].set_xlabel("t [s]")\n'
        'for a in ax: a.grid(alpha=0.3)\n'
        'fig.tight_layout()'),
]


def write(name, cells):
    nb = new_notebook(cells=cells)
    # Fixed cell ids: nbformat draws random ones, which would make every
    # regeneration a diff.
    stem = os.path.splitext(name)[0]
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"{stem}-{i}"
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    path = os.path.join(HERE, name)
    with open(path, "w") as f:
        nbformat.write(nb, f)


if __name__ == "__main__":
    write("figure2.ipynb", FIGURE2)
    write("identification.ipynb", IDENTIFICATION)
    write("tuning.ipynb", TUNING)
