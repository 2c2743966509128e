#!/usr/bin/python3
"""Pictures of hsd outputs, drawn with matplotlib.

The hsd command line calls this script; so do the notebooks. Every picture is
written to a temporary file and renamed, so a failed run leaves no partial
PNG. Usage:

    plot.py figure2 SIM.csv OUT.png      the paper's Fig. 2 panels
"""
import argparse
import os
import sys
import tempfile


def _pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        return plt
    except ImportError as e:  # pragma: no cover - depends on the machine
        sys.exit(f"plot.py: matplotlib is not available ({e}); "
                 "install python3-matplotlib to get the pictures")


def _save(fig, path):
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".plot.", suffix=".png", dir=folder)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; outputs are not
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _read_csv(path):
    import pandas as pd
    return pd.read_csv(path, comment="#")


# Panels of the paper's Fig. 2: (column, scale to the plotted unit, label).
FIGURE2_PANELS = [
    ("x_p", 1e3, "displacement x_p [mm]"),
    ("v_p", 1.0, "velocity v_p [m/s]"),
    ("a_p", 1.0, "acceleration a_p [m/s²]"),
    (("p1", "p2"), 1e-6, "pressures p1, p2 [MPa]"),
    ("x_s", 1e3, "spool displacement x_s [mm]"),
    ("v_s", 1.0, "spool velocity v_s [m/s]"),
]


def figure2(sim_csv, out_png, title=None):
    plt = _pyplot()
    d = _read_csv(sim_csv)
    missing = [c for c in ("t", "u", "x_p", "v_p", "a_p", "p1", "p2", "x_s",
                           "v_s") if c not in d.columns]
    if missing:
        sys.exit(f"plot.py: {sim_csv}: missing columns {', '.join(missing)}")
    fig, axes = plt.subplots(len(FIGURE2_PANELS) + 1, 1, figsize=(8, 12),
                             sharex=True)
    axes[0].plot(d["t"], d["u"], color="0.3")
    axes[0].set_ylabel("coil voltage u [V]")
    for ax, (col, scale, label) in zip(axes[1:], FIGURE2_PANELS):
        if isinstance(col, tuple):
            for c in col:
                ax.plot(d["t"], d[c] * scale, label=c)
            ax.legend(loc="best")
        else:
            ax.plot(d["t"], d[col] * scale)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(title or "Dynamic characteristics of the drive (Fig. 2 case)")
    fig.tight_layout()
    _save(fig, out_png)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    sub = parser.add_subparsers(dest="kind", required=True)
    f2 = sub.add_parser("figure2", help="the paper's Fig. 2 panels")
    f2.add_argument("sim_csv")
    f2.add_argument("out_png")
    f2.add_argument("--title")
    args = parser.parse_args(argv)
    if args.kind == "figure2":
        figure2(args.sim_csv, args.out_png, args.title)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
