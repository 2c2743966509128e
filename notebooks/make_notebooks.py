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
import os, subprocess, sys
import numpy as np
import pandas as pd
ROOT = os.path.abspath(os.path.join(os.getcwd(), "..")) if os.path.basename(os.getcwd()) == "notebooks" else os.getcwd()
HSD = os.environ.get("HSD_BIN", os.path.join(ROOT, "build", "app", "hsd"))
OUT = os.environ.get("HSD_NOTEBOOK_OUT", os.path.join(ROOT, "out", "notebooks"))
os.makedirs(OUT, exist_ok=True)
sys.path.insert(0, os.path.join(ROOT, "tools"))
import plot

def hsd(*args):
    """Runs hsd and fails the notebook with its message when it fails."""
    r = subprocess.run([HSD, *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"hsd {' '.join(args)} failed ({r.returncode}):\\n{r.stderr}")
    return r
'''

FIGURE2 = [
    new_markdown_cell(
        "# Fig. 2 of Woś & Dindorf: dynamic characteristics at 100 kg\n\n"
        "The nominal drive (`datasets/nominal.toml`, MODEL.md section 3) under a "
        "±1.5 V square coil voltage starting at 0.05 s (the paper does not give its "
        "input; this one shows both valve directions). `hsd simulate` integrates the "
        "6-state model with CVODES; this notebook draws the seven characteristics of "
        "the paper's Fig. 2 and checks two numbers against hand calculations."),
    new_code_cell(COMMON),
    new_code_cell(
        'sim_csv = os.path.join(OUT, "figure2.csv")\n'
        'hsd("simulate", "--params", os.path.join(ROOT, "datasets", "nominal.toml"),\n'
        '    "--signal", "square:amplitude=1.5,frequency=1,start=0.05",\n'
        '    "--duration", "1", "--rate", "1000", "--out", sim_csv, "--quiet")\n'
        'd = pd.read_csv(sim_csv)\n'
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


def write(name, cells):
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    path = os.path.join(HERE, name)
    with open(path, "w") as f:
        nbformat.write(nb, f)


if __name__ == "__main__":
    write("figure2.ipynb", FIGURE2)
