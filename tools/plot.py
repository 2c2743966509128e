#!/usr/bin/python3
"""Pictures of hsd outputs, drawn with matplotlib.

The hsd command line calls this script; so do the notebooks. Every picture is
written to a temporary file and renamed, so a failed run leaves no partial
PNG. Usage:

    plot.py figure2 SIM.csv OUT.png      the paper's Fig. 2 panels
    plot.py calibrate DIR                the pictures of an hsd calibrate
                                         folder (reads report.json, writes
                                         traces.png, residuals.png,
                                         diagnostics.png, parameters.png,
                                         steps.png and plots.json listing
                                         them)
    plot.py diagnostics JSON OUT.png     the mismatch diagnostics of hsd
                                         compare --diagnostics (first set
                                         unless --set N)
    plot.py bode MODEL.csv OUT.png       hsd bode's responses (--data the
                                         estimate, --label per set)
    plot.py profile CSV OUT.png          hsd profile --out's profile with
                                         --estimate E --wald LO:HI
                                         --interval LO:HI --threshold T
                                         [--lower-open] [--upper-open]
                                         [--log] (hsd profile --plot)

Exit codes: 0 drawn, 1 an input is unusable, 3 matplotlib or pandas is
missing (hsd calibrate then skips the pictures and says so), 130 and 143
interrupted by SIGINT and SIGTERM (quietly: the temporary file of the
picture being drawn is removed, the finished ones stay).
"""
import os
import signal
import sys

# Set once main's try block is entered: before that nothing is written, and
# an exception raised from the handler would escape as a traceback.
_unwinding = False


class Interrupted(BaseException):
    """SIGINT or SIGTERM: unwinds (removing temporary files) to main."""

    def __init__(self, signum):
        super().__init__(signum)
        self.exit_code = 128 + signum


def _interrupted(signum, _frame):
    # Once: a second signal must not interrupt the unwinding.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if not _unwinding:
        os._exit(128 + signum)
    raise Interrupted(signum)


# First, before the imports: an interrupt during them is quiet too. Only
# when run as a script: a notebook that imports this module keeps its own
# handlers. hsd calibrate starts the script with SIGINT ignored (a Ctrl-C
# reaches it as hsd's SIGTERM, also before this line), which stays so.
if __name__ == "__main__":
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, _interrupted)
    signal.signal(signal.SIGTERM, _interrupted)

import argparse  # noqa: E402
import tempfile  # noqa: E402


LIBRARY_MISSING = 3


def _pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import pandas  # noqa: F401  (every reader below needs it)
        return plt
    except ImportError as e:  # pragma: no cover - depends on the machine
        print(f"plot.py: matplotlib or pandas is not available ({e}); "
              "install python3-matplotlib and python3-pandas to get the "
              "pictures", file=sys.stderr)
        sys.exit(LIBRARY_MISSING)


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


# Channels of a compare.csv in plotting units: (column, scale, label).
CHANNEL_UNITS = {
    "x_p": (1e3, "x_p [mm]"),
    "p1": (1e-5, "p1 [bar]"),
    "p2": (1e-5, "p2 [bar]"),
    "x_s": (1e3, "x_s [mm]"),
}
SET_STYLE = {"nominal": dict(color="tab:orange", lw=0.8),
             "calibrated": dict(color="tab:blue", lw=0.8)}


def _load_report(folder):
    import json
    path = os.path.join(folder, "report.json")
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"plot.py: {path}: {e}")


def _compare_channels(d):
    return [c for c in CHANNEL_UNITS if c in d.columns
            and f"{c}_segments_1" in d.columns]


def _zoom_window(t, width=1.0):
    """A window of width seconds in the middle of the log, for detail."""
    mid = 0.5 * (t.iloc[0] + t.iloc[-1])
    return mid - 0.5 * width, mid + 0.5 * width


def calibrate_traces(plt, folder, report, d):
    channels = _compare_channels(d)
    sets = report["compare"]["sets"]
    lo, hi = _zoom_window(d["t"])
    fig, axes = plt.subplots(len(channels), 2, figsize=(13, 2.6 * len(channels)),
                             squeeze=False, gridspec_kw={"width_ratios": [2, 1]})
    for row, ch in enumerate(channels):
        scale, label = CHANNEL_UNITS[ch]
        for col, (a, b) in enumerate([(d["t"].iloc[0], d["t"].iloc[-1]),
                                      (lo, hi)]):
            ax = axes[row][col]
            w = (d["t"] >= a) & (d["t"] <= b)
            ax.plot(d["t"][w], d[ch][w] * scale, color="0.2", lw=0.6,
                    label="measured")
            for s in sets:
                y = d[f"{ch}_segments_{s['column_suffix']}"][w] * scale
                fit = _fit_of(s, "segments", ch)
                ax.plot(d["t"][w], y, label=f"{s['label']} ({fit})",
                        **SET_STYLE.get(s["label"], {}))
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(label)
            if row == 0:
                ax.set_title("whole validation log" if col == 0
                             else f"detail {a:.1f}-{b:.1f} s")
            if col == 1:
                ax.legend(loc="best", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    fig.suptitle("Validation log: measured and simulated (shooting segments of "
                 f"{report['compare']['segment_length_s']:g} s started from "
                 "the data); fit % in the legend")
    fig.tight_layout()
    _save(fig, os.path.join(folder, "traces.png"))
    return "traces.png"


def _fit_of(s, mode, ch):
    for c in s.get(mode, {}).get("channels", []):
        if c["channel"] == ch and c["fit_percent"] is not None:
            return f"fit {c['fit_percent']:.1f} %"
    return "fit n/a"


def calibrate_residuals(plt, folder, report, d):
    channels = _compare_channels(d)
    sets = report["compare"]["sets"]
    fig, axes = plt.subplots(len(channels), 2, figsize=(13, 2.4 * len(channels)),
                             squeeze=False, gridspec_kw={"width_ratios": [3, 1]})
    for row, ch in enumerate(channels):
        scale, label = CHANNEL_UNITS[ch]
        ax, hx = axes[row]
        for s in sets:
            r = (d[f"{ch}_segments_{s['column_suffix']}"] - d[ch]) * scale
            rms = float((r ** 2).mean() ** 0.5)
            style = SET_STYLE.get(s["label"], {})
            ax.plot(d["t"], r, label=f"{s['label']} (RMS {rms:.3g})",
                    alpha=0.8, **style)
            hx.hist(r.dropna(), bins=80, histtype="step",
                    color=style.get("color"), label=s["label"])
        ax.axhline(0, color="0.2", lw=0.5)
        ax.set_ylabel(f"model - data, {label}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        hx.set_xlabel(label)
        hx.grid(True, alpha=0.3)
    axes[-1][0].set_xlabel("time t [s]")
    fig.suptitle("Validation residuals over the shooting segments, nominal and "
                 "calibrated")
    fig.tight_layout()
    _save(fig, os.path.join(folder, "residuals.png"))
    return "residuals.png"


# The residual maps of the diagnostics, as drawn: (variable, scale, label).
DIAGNOSTIC_MAPS = [
    ("x_s", 1e3, "spool opening x_s [mm]"),
    ("v_p", 1e3, "piston velocity v_p [mm/s]"),
    ("pressure", 1e-5, "chamber pressure [bar]"),
    ("supply_draw", 6e4, "flow drawn from P [l/min]"),
    ("t", 1.0, "time t [s]"),
]


def diagnostics_figure(plt, diag, out_png, title):
    """Per channel: the residual autocorrelation and its cross-correlation
    with u with their bands (MATLAB resid), then the mean residual binned by
    each map's variable with its standard error; significant bins filled."""
    channels = diag.get("channels", [])
    if not diag.get("ok") or not channels:
        return False
    cols = 2 + len(DIAGNOSTIC_MAPS)
    fig, axes = plt.subplots(len(channels), cols,
                             figsize=(3.0 * cols, 2.5 * len(channels)),
                             squeeze=False)
    lags = list(range(diag["max_lag"] + 1))
    xlags = list(range(-diag["max_lag"], diag["max_lag"] + 1))
    for row, c in enumerate(channels):
        scale, label = CHANNEL_UNITS.get(c["channel"], (1.0, c["unit"]))
        ax = axes[row][0]
        ax.bar(lags[1:], c["autocorrelation"][1:], color="C0", width=0.7)
        band = c["autocorrelation_band"]
        ax.axhspan(-band, band, color="0.85", zorder=0)
        ax.set_title(f"{c['channel']}: autocorrelation "
                     f"(Ljung-Box p {c['ljung_box_p']:.2g})", fontsize=8)
        ax.set_xlabel("lag [samples]", fontsize=8)
        ax = axes[row][1]
        ax.bar(xlags, c["cross_correlation"], color="C1", width=0.7)
        band = c["cross_correlation_band"]
        ax.axhspan(-band, band, color="0.85", zorder=0)
        ax.set_title(f"{c['channel']}: cross-correlation with u", fontsize=8)
        ax.set_xlabel("lag of the residual after u [samples]", fontsize=8)
        maps = {m["variable"]: m for m in c["maps"]}
        for i, (var, xscale, xlabel) in enumerate(DIAGNOSTIC_MAPS):
            ax = axes[row][2 + i]
            m = maps.get(var)
            if m is None:
                ax.set_visible(False)
                continue
            bins = [b for b in m["bins"] if b["samples"] > 0]
            x = [b["center"] * xscale for b in bins]
            y = [b["mean"] * scale for b in bins]
            e = [b["standard_error"] * scale * diag["threshold_z"]
                 for b in bins]
            ax.errorbar(x, y, yerr=e, fmt="none", ecolor="0.5", lw=0.8)
            for xi, yi, b in zip(x, y, bins):
                ax.plot(xi, yi, "o", ms=4, color="C3",
                        mfc="C3" if b["significant"] else "white")
            ax.axhline(0, color="0.2", lw=0.5)
            ax.set_xlabel(xlabel, fontsize=8)
            if i == 0:
                ax.set_ylabel(f"mean residual, {label}", fontsize=8)
        for ax in axes[row]:
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
    findings = diag.get("findings", [])
    text = "\n".join(f["message"] for f in findings) or \
        "no significant residual structure"
    fig.suptitle(f"{title}; bars: threshold x standard error "
                 f"(|z| > {diag['threshold_z']:.3g}, family-wise level "
                 f"{100 * diag['family_level']:g} %), filled: significant",
                 fontsize=9)
    fig.text(0.01, 0.005, text, fontsize=7, va="bottom", family="monospace")
    fig.tight_layout(rect=(0, 0.02 + 0.018 * len(findings), 1, 0.97))
    _save(fig, out_png)
    return True


def calibrate_diagnostics(plt, folder, report):
    diag = report.get("identification", {}).get("diagnostics")
    if not diag or not diag.get("ok"):
        return None
    if diagnostics_figure(plt, diag, os.path.join(folder, "diagnostics.png"),
                          "Mismatch diagnostics of the training fit"):
        return "diagnostics.png"
    return None


def diagnostics(json_path, out_png, set_number):
    import json
    plt = _pyplot()
    with open(json_path) as f:
        data = json.load(f)
    sets = data.get("sets", [])
    if not 1 <= set_number <= len(sets):
        print(f"plot.py: {json_path} has {len(sets)} sets, no set "
              f"{set_number}", file=sys.stderr)
        return 1
    s = sets[set_number - 1]
    if not diagnostics_figure(plt, s["diagnostics"], out_png,
                              f"Mismatch diagnostics of {s['params']} on "
                              f"{data.get('data', '')} ({s['mode']})"):
        print(f"plot.py: set {set_number} has no diagnosis: "
              f"{s['diagnostics'].get('message', '')}", file=sys.stderr)
        return 1
    return 0


def calibrate_parameters(plt, folder, report):
    params = report.get("parameters", [])
    if not params:
        return None
    fig, ax = plt.subplots(figsize=(9, 0.55 * len(params) + 1.6))
    for i, p in enumerate(params):
        nominal = p["nominal"]
        if not nominal:
            continue  # a ratio to 0 says nothing
        est = p["estimate"] / nominal
        lo, hi = p["lower95"], p["upper95"]
        if lo is not None and hi is not None and p["identifiable"]:
            ax.errorbar([est], [i], xerr=[[est - lo / nominal],
                                          [hi / nominal - est]],
                        fmt="o", color="tab:blue", capsize=4,
                        label="calibrated, 95 % interval" if i == 0 else None)
        else:
            ax.plot([est], [i], "o", mfc="none", color="tab:red",
                    label="calibrated, not determined")
        if "truth" in p:
            ax.plot([p["truth"] / nominal], [i], "x", color="k", ms=9,
                    label="truth" if i == 0 else None)
    ax.axvline(1.0, color="tab:orange", lw=1.5, label="nominal")
    ax.set_yticks(range(len(params)))
    ax.set_yticklabels([f"{p['key']} [{p['unit']}]" for p in params])
    ax.invert_yaxis()
    ax.set_xscale("log")
    from matplotlib.ticker import FuncFormatter
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    ax.xaxis.set_major_formatter(plain)
    ax.xaxis.set_minor_formatter(plain)
    ax.tick_params(axis="x", which="minor", labelsize=7)
    ax.set_xlabel("value / nominal value")
    ax.grid(True, which="both", axis="x", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, l in zip(handles, labels):
        seen.setdefault(l, h)
    ax.legend(seen.values(), seen.keys(), loc="best", fontsize=8)
    ax.set_title("Identified parameters against nominal"
                 + (" and truth" if any("truth" in p for p in params) else ""))
    fig.tight_layout()
    _save(fig, os.path.join(folder, "parameters.png"))
    return "parameters.png"


def calibrate_steps(plt, folder, report):
    traces = report.get("files", {}).get("closed_loop", [])
    if not traces:
        return None
    plants = list(dict.fromkeys(t["plant"] for t in traces))
    fig, axes = plt.subplots(3, len(plants), figsize=(6.5 * len(plants), 8.5),
                             squeeze=False, sharex=True,
                             gridspec_kw={"height_ratios": [3, 2, 1]})
    for col, plant in enumerate(plants):
        ax, ex, ux = axes[0][col], axes[1][col], axes[2][col]
        ref_drawn = False
        for t in (t for t in traces if t["plant"] == plant):
            d = _read_csv(os.path.join(folder, t["file"]))
            if not ref_drawn:
                ax.plot(d["t"], d["x_ref"] * 1e3, color="0.2", lw=1,
                        ls="--", label="reference")
                ref_drawn = True
            style = dict(SET_STYLE.get(t["design"], {}))
            style["lw"] = 1.3
            ax.plot(d["t"], d["x_p"] * 1e3, label=f"{t['design']} design",
                    **style)
            ex.plot(d["t"], (d["x_p"] - d["x_ref"]) * 1e3, **style)
            ux.plot(d["t"], d["u"], **style)
        ax.set_title(f"{plant} plant, {traces[0]['mass']:g} kg")
        ax.set_ylabel("x_p [mm]")
        ax.legend(loc="best", fontsize=8)
        # The error near the settled value is what the designs differ in.
        ex.set_ylim(-2, 2)
        ex.set_ylabel("x_p - x_ref [mm]\n(clipped at ±2)")
        ux.set_ylabel("u [V]")
        ux.set_xlabel("time t [s]")
        for a in (ax, ex, ux):
            a.grid(True, alpha=0.3)
    fig.suptitle("Closed-loop step responses: each design is the linearising "
                 "controller on its own model with the gains tuned on it")
    fig.tight_layout()
    _save(fig, os.path.join(folder, "steps.png"))
    return "steps.png"


def calibrate(folder):
    import json
    plt = _pyplot()
    report = _load_report(folder)
    drawn = []
    if "compare" in report:
        d = _read_csv(os.path.join(folder, report["files"]["compare"]))
        drawn.append(calibrate_traces(plt, folder, report, d))
        drawn.append(calibrate_residuals(plt, folder, report, d))
    drawn.append(calibrate_diagnostics(plt, folder, report))
    drawn.append(calibrate_parameters(plt, folder, report))
    drawn.append(calibrate_steps(plt, folder, report))
    drawn = [f for f in drawn if f]
    listing = os.path.join(folder, "plots.json")
    fd, tmp = tempfile.mkstemp(prefix=".plots.", suffix=".json", dir=folder)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(drawn, f)
        os.chmod(tmp, 0o644)
        os.replace(tmp, listing)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def bode(model_csv, out_png, data_csv=None, labels=None):
    """hsd bode's responses: u to x_p of each parameter set (magnitude and
    phase), the closed loop T and S when present, and with data_csv the
    log's Welch estimate (coherence shading its reliability) over each set's
    model at the same frequencies."""
    plt = _pyplot()
    m = _read_csv(model_csv)
    sets = sorted(int(c.rsplit("_", 1)[1]) for c in m.columns
                  if c.startswith("x_p_mag_db_"))
    names = (labels or []) + ["set %d" % i for i in sets[len(labels or []):]]
    closed = any(c.startswith("T_mag_db_") for c in m.columns)
    rows = 3 if data_csv or closed else 2
    fig, ax = plt.subplots(rows, 1, figsize=(8, 3 * rows), sharex=False)
    for i, name in zip(sets, names):
        ax[0].semilogx(m["f_hz"], m["x_p_mag_db_%d" % i], label=name)
        ax[1].semilogx(m["f_hz"], m["x_p_phase_deg_%d" % i], label=name)
    ax[0].set_ylabel("|x_p / u| [dB m/V]")
    ax[1].set_ylabel("phase [deg]")
    ax[0].set_title("open loop u to x_p, linearised at rest")
    if data_csv:
        d = _read_csv(data_csv)
        good = d["coherence"] > 0.8
        ax[0].semilogx(d["f_hz"][good], d["data_mag_db"][good], ".",
                       color="k", label="log (coherence > 0.8)")
        ax[1].semilogx(d["f_hz"][good], d["data_phase_deg"][good], ".",
                       color="k")
        ax[2].semilogx(d["f_hz"], d["coherence"], color="k")
        ax[2].set_ylabel("coherence [-]")
        ax[2].set_ylim(0, 1.05)
    elif closed:
        for i, name in zip(sets, names):
            ax[2].semilogx(m["f_hz"], m["T_mag_db_%d" % i],
                           label="T " + name)
            ax[2].semilogx(m["f_hz"], m["S_mag_db_%d" % i], "--",
                           label="S " + name)
        ax[2].axhline(-3, color="grey", lw=0.5)
        ax[2].set_ylabel("closed loop [dB]")
        ax[2].legend(fontsize=8)
    for a in ax:
        a.grid(True, which="both", lw=0.3)
        a.set_xlim(m["f_hz"].min(), m["f_hz"].max())
    ax[0].legend(fontsize=8)
    ax[-1].set_xlabel("frequency [Hz]")
    fig.tight_layout()
    _save(fig, out_png)
    plt.close(fig)


def _interval(text):
    """LO:HI to two floats (argparse's type)."""
    try:
        lo, hi = text.split(":")
        return float(lo), float(hi)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"'{text}' is not LO:HI (two numbers)") from None


def profile(csv_path, out_png, estimate, wald, interval, threshold,
            lower_open=False, upper_open=False, log=False):
    """hsd profile's picture: the cost rise over the reduced chi-square
    (delta) at each point against the parameter, the 95 % threshold, the
    likelihood-ratio interval (an open side drawn as an arrow to the
    range's end) and the Wald interval, the estimate between."""
    import math
    plt = _pyplot()
    import pandas as pd
    try:
        d = _read_csv(csv_path)
    except (OSError, ValueError, pd.errors.ParserError) as e:
        sys.exit(f"plot.py: {csv_path}: not a profile CSV ({e})")
    key = d.columns[0] if len(d.columns) else ""
    missing = [c for c in ("ok", "cost", "delta") if c not in d.columns]
    if missing or key in ("", "ok", "cost", "delta"):
        sys.exit(f"plot.py: {csv_path}: not an hsd profile --out table: "
                 f"the columns must be KEY,ok,cost,delta,... (missing "
                 f"{', '.join(missing) or 'the parameter column'})")
    values = pd.to_numeric(d[key], errors="coerce")
    delta = pd.to_numeric(d["delta"], errors="coerce")
    ok = pd.to_numeric(d["ok"], errors="coerce") == 1
    if values.isna().any() or not ok.any():
        sys.exit(f"plot.py: {csv_path}: the {key} column must hold numbers "
                 "and one point at least must have ok = 1")
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(values[ok], delta[ok], "o-", color="C0", label="profile")
    if (~ok).any():
        top = max(threshold, delta[ok].max())
        ax.plot(values[~ok], [top] * int((~ok).sum()), "x", color="C3",
                label="re-fit failed")
    ax.axhline(threshold, color="k", lw=0.8, ls="--",
               label=f"95 % threshold χ²₁(0.95)/2 = {threshold:.3g}")
    lo, hi = interval
    ax.axvspan(lo, hi, color="C0", alpha=0.12,
               label="likelihood-ratio 95 %" +
               (" (open: " + ", ".join(
                   s for s, o in (("lower", lower_open),
                                  ("upper", upper_open)) if o) + ")"
                if lower_open or upper_open else ""))
    for end, is_open, sign in ((lo, lower_open, -1), (hi, upper_open, 1)):
        if is_open:
            ax.annotate("open", xy=(end, threshold), xytext=(end, 0.5 * threshold),
                        ha="left" if sign < 0 else "right", color="C0",
                        arrowprops=dict(arrowstyle="->", color="C0"))
    if all(math.isfinite(v) for v in wald):  # NaN: no Wald std
        ax.axvline(wald[0], color="C1", lw=1.2, ls=":", label="Wald 95 %")
        ax.axvline(wald[1], color="C1", lw=1.2, ls=":")
    ax.axvline(estimate, color="grey", lw=0.8, label="estimate")
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(key)
    ax.set_ylabel("Δ cost / reduced χ² [-]")
    ax.set_ylim(bottom=min(0.0, float(delta[ok].min())))
    ax.set_title(f"profile likelihood of {key}")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, out_png)
    plt.close(fig)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    sub = parser.add_subparsers(dest="kind", required=True)
    f2 = sub.add_parser("figure2", help="the paper's Fig. 2 panels")
    f2.add_argument("sim_csv")
    f2.add_argument("out_png")
    f2.add_argument("--title")
    cal = sub.add_parser("calibrate", help="the pictures of hsd calibrate")
    cal.add_argument("folder")
    dg = sub.add_parser("diagnostics",
                        help="the mismatch diagnostics of hsd compare")
    dg.add_argument("json")
    dg.add_argument("out_png")
    dg.add_argument("--set", type=int, default=1)
    bd = sub.add_parser("bode", help="the frequency responses of hsd bode")
    bd.add_argument("model_csv")
    bd.add_argument("out_png")
    bd.add_argument("--data", help="hsd bode --data-out's estimate")
    bd.add_argument("--label", action="append",
                    help="name of each set in order (repeatable)")
    pr = sub.add_parser("profile", help="the profile of hsd profile --out")
    pr.add_argument("csv")
    pr.add_argument("out_png")
    pr.add_argument("--estimate", type=float, required=True)
    pr.add_argument("--wald", type=_interval, required=True)
    pr.add_argument("--interval", type=_interval, required=True)
    pr.add_argument("--threshold", type=float, required=True)
    pr.add_argument("--lower-open", action="store_true")
    pr.add_argument("--upper-open", action="store_true")
    pr.add_argument("--log", action="store_true",
                    help="logarithmic axis (a log-scale parameter)")
    args = parser.parse_args(argv)
    if args.kind == "figure2":
        figure2(args.sim_csv, args.out_png, args.title)
    elif args.kind == "calibrate":
        calibrate(args.folder)
    elif args.kind == "bode":
        bode(args.model_csv, args.out_png, args.data, args.label)
    elif args.kind == "profile":
        profile(args.csv, args.out_png, args.estimate, args.wald,
                args.interval, args.threshold, args.lower_open,
                args.upper_open, args.log)
    elif args.kind == "diagnostics":
        return diagnostics(args.json, args.out_png, args.set)
    return 0


if __name__ == "__main__":
    try:
        _unwinding = True
        sys.exit(main(sys.argv[1:]))
    except Interrupted as e:
        # The caller (hsd calibrate, a shell) says what was kept.
        os._exit(e.exit_code)
