"""Each binding of the hsd module against the CLI on the same input.

Usage: module_test.py HSD_BINARY WORK_DIR (PYTHONPATH holds the build's
python/ folder). Exits non-zero on the first mismatch.
"""
import csv
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd

import hsd

HSD, WORK = sys.argv[1], sys.argv[2]
SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
TRUTH = os.path.join(SRC, "datasets", "rig_a", "truth.toml")
TRAIN = os.path.join(SRC, "datasets", "rig_a", "train.csv")
shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)


def run(*args, ok=(0,)):
    r = subprocess.run([HSD, *args], capture_output=True, text=True)
    assert r.returncode in ok, (args, r.returncode, r.stderr)
    return r


def w(name):
    return os.path.join(WORK, name)


def expect_error(call, exception, message):
    try:
        call()
    except exception as e:
        assert str(e) == message, (str(e), message)
        return
    raise AssertionError("no %s: %s" % (exception.__name__, message))


# A 1.2 s piece of rig_a's training log: every binding runs on it.
with open(TRAIN) as f:
    lines = f.readlines()
with open(w("short.csv"), "w") as f:
    f.writelines(lines[:1201])
log = pd.read_csv(w("short.csv"))

# --- the parameter table and parameter files ----------------------------
table = hsd.param_table()
keys = [r["key"] for r in table]
assert "cylinder.piston_area" in keys and "controller.a1" in keys, keys
# hsd params lists the plant rows: key, default, unit and range as the
# table's (columns apart by spaces, units may hold one).
listed = [line.split() for line in run("params").stdout.splitlines()]
rows = {r["key"]: r for r in table}
for line in listed:
    r = rows[line[0]]
    assert line[1] == "derived" or float(line[1]) == r["nominal"], (line, r)
    assert " ".join(line[2:]).startswith(r["unit"] + " " + r["range"] + " "), \
        (line, r)
assert [line[0] for line in listed] == \
    [k for k in keys if not k.startswith("controller.")], "hsd params order"
params = hsd.load_params(TRUTH)
assert list(params) == keys, "load_params gives every key in table order"
hsd.save_params(params, w("saved.toml"))
again = hsd.load_params(w("saved.toml"))
for k in keys:
    a, b = params[k], again[k]
    assert a == b or (math.isnan(a) and math.isnan(b)), (k, a, b)
# The saved file is the one the formatter writes: the CLI reads it alike.
run("check", "--data", w("short.csv"), "--params", w("saved.toml"))

# Errors carry the CLI's messages.
with open(w("bad.toml"), "w") as f:
    f.write("[cylinder]\npiston_area = -1\n")
cli = run("simulate", "--params", w("bad.toml"), "--signal", "const",
          "--out", w("x.csv"), ok=(2,))
prefix = "hsd simulate: error: "
message = cli.stderr.strip().splitlines()[0][len(prefix):]
expect_error(lambda: hsd.load_params(w("bad.toml")), ValueError, message)
# A dict key is the library's message, which --set prefixes with the
# override it came from.
cli = run("simulate", "--set", "cylinder.piston_aera=1", "--signal", "const",
          "--out", w("x.csv"), ok=(2,)).stderr.strip()[len(prefix):]
expect_error(lambda: hsd.save_params({"cylinder.piston_aera": 1}, w("y.toml")),
             ValueError,
             cli[len("override 'cylinder.piston_aera=1': "):])

# --- simulate: the CLI's output columns, bit for bit (shortest form) ----
run("simulate", "--params", TRUTH, "--input", w("short.csv"), "--out",
    w("sim.csv"), "--quiet")
cli = pd.read_csv(w("sim.csv"), dtype=str)
mod = hsd.simulate(TRUTH, log["t"].to_numpy(), log["u"].to_numpy(),
                   force=log["force"].to_numpy())
assert list(mod) == list(cli.columns), (list(mod), list(cli.columns))
for c in cli.columns:
    assert len(mod[c]) == len(cli[c]), c
    # float() rounds correctly: the shortest round-trip text reads back as
    # the very double the module returns.
    back = [float(v) for v in cli[c]]
    bad = [i for i in range(len(back)) if back[i] != mod[c][i]]
    assert not bad, (c, bad[:3], repr(mod[c][bad[0]]), cli[c][bad[0]])
# A dict of parameters is the file's values.
mod2 = hsd.simulate(params, log["t"].to_numpy(), log["u"].to_numpy(),
                    force=log["force"].to_numpy())
assert np.array_equal(mod2["x_p"], mod["x_p"])

# --- check ------------------------------------------------------------
cli = run("check", "--data", w("short.csv"), "--params", TRUTH)
mod = hsd.check(TRUTH, w("short.csv"))
assert mod["report"] in cli.stdout, (mod["report"], cli.stdout)
arrays = {c: log[c].to_numpy() for c in log.columns}
assert hsd.check(TRUTH, arrays)["report"].splitlines()[1:] == \
    mod["report"].splitlines()[1:]

# --- compare, and compare --report ---------------------------------------
run("compare", "--data", w("short.csv"), "--params", TRUTH, "--report",
    w("compare.json"))
with open(w("compare.json")) as f:
    cli = json.load(f)
mod = hsd.compare(w("short.csv"), [TRUTH])
assert mod["report"] == cli, (mod["report"], cli)
assert cli["sets"][0]["runs"]["segments"]["channels"][0]["channel"] == "x_p"
assert len(mod["predicted"][0]["segments"]["x_p"]) == len(log)

# --- identify: the same fit, the same report ---------------------------
fit = ["--free", "friction.viscous,friction.coulomb", "--max-iterations", "4",
       "--threads", "1"]
run("identify", "--params", TRUTH, "--data", w("short.csv"), "--out",
    w("cal.toml"), "--report", w("report.json"), "--quiet", *fit)
with open(w("report.json")) as f:
    cli = json.load(f)
lines_seen = []
mod = hsd.identify(TRUTH, w("short.csv"),
                   free=["friction.viscous,friction.coulomb"],
                   max_iterations=4, threads=1, progress=lines_seen.append)
assert lines_seen, "identify called its progress callback"
for a, b in zip(mod["report"]["parameters"], cli["parameters"]):
    assert a["key"] == b["key"] and a["estimate"] == b["estimate"], (a, b)
calibrated = hsd.load_params(w("cal.toml"))
for k in ("friction.viscous", "friction.coulomb"):
    assert mod["params"][k] == calibrated[k], k
# A log that cannot be fitted fails with identify's message.
cli = run("identify", "--data", w("short.csv"), "--free", "bogus.key",
          "--out", w("z.toml"), ok=(2,))
expect_error(lambda: hsd.identify(None, w("short.csv"), free=["bogus.key"]),
             ValueError, cli.stderr.strip()[len("hsd identify: error: "):])

# --- identify, compare on several logs: --data A --data B, --experiments --
# 1.2 s of each rig_b log (20 kg and 125 kg); the second written as a rig
# might: ';'-separated, the position in mm under its own name, which the
# experiments file maps back.
RIG_B = os.path.join(SRC, "datasets", "rig_b")
START_B = os.path.join(RIG_B, "truth_20kg.toml")
for name in ("m20", "m125"):
    with open(os.path.join(RIG_B, name + ".csv")) as f:
        head = f.readlines()[:1201]
    with open(w(name + ".csv"), "w") as f:
        f.writelines(head)
m125 = pd.read_csv(w("m125.csv"))
m125.insert(2, "pos_mm", m125.pop("x_p") * 1e3)
m125.to_csv(w("m125_mm.csv"), sep=";", index=False)
with open(w("exp.toml"), "w") as f:
    f.write('[[log]]\ndata = "m20.csv"\nset = { "load.mass" = 20.0 }\n\n'
            '[[log]]\ndata = "m125_mm.csv"\nset = { "load.mass" = 125.0 }\n'
            'columns = { x_p = "pos_mm:mm" }\nseparator = ";"\n')
assert hsd.read_experiments(w("exp.toml")) == [
    {"data": "m20.csv", "path": w("m20.csv"), "set": {"load.mass": 20.0},
     "columns": {}, "separator": "", "line": 2},
    {"data": "m125_mm.csv", "path": w("m125_mm.csv"),
     "set": {"load.mass": 125.0}, "columns": {"x_p": "pos_mm:mm"},
     "separator": ";", "line": 6}], hsd.read_experiments(w("exp.toml"))


def same_report(a, b):
    """The reports of one fit, but for when and how long it ran."""
    a, b = dict(a), dict(b)
    for k in ("date", "wall_time_s"):
        a.pop(k), b.pop(k)
    assert a == b, [(k, a.get(k), b.get(k)) for k in set(a) | set(b)
                    if a.get(k) != b.get(k)]


multi = ["--free", "friction.viscous,friction.coulomb,load.mass",
         "--max-iterations", "3", "--threads", "1"]
run("identify", "--params", START_B, "--experiments", w("exp.toml"),
    "--per-log", "load.mass", "--out", w("cal_b.toml"), "--report",
    w("report_b.json"), "--quiet", *multi)
with open(w("report_b.json")) as f:
    cli = json.load(f)
mod = hsd.identify(START_B, experiments=w("exp.toml"), per_log=["load.mass"],
                   free=["friction.viscous,friction.coulomb,load.mass"],
                   max_iterations=3, threads=1)
same_report(mod["report"], cli)
# Per log: its residual statistics and fit %, its own load.mass; the shared
# estimates once; each log's set holds both.
assert [l["file"] for l in cli["logs"]] == [w("m20.csv"), w("m125_mm.csv")]
assert [p["key"] for p in cli["parameters"]] == \
    ["friction.viscous", "friction.coulomb"], cli["parameters"]
for l, s in zip(cli["logs"], mod["logs"]):
    assert l["channels"] and "fit_percent" in l["channels"][0], l
    assert [p["key"] for p in l["parameters"]] == ["load.mass"], l
    assert s["name"] == l["file"], (s["name"], l["file"])
    assert s["params"]["load.mass"] == l["parameters"][0]["estimate"]
    assert s["params"]["friction.viscous"] == \
        mod["params"]["friction.viscous"]
cal_b = hsd.load_params(w("cal_b.toml"))
assert mod["params"]["friction.coulomb"] == cal_b["friction.coulomb"]
# --data A --data B: every parameter shared.
run("identify", "--params", START_B, "--data", w("m20.csv"), "--data",
    w("m125.csv"), "--out", w("cal_ab.toml"), "--report", w("report_ab.json"),
    "--quiet", *fit)
with open(w("report_ab.json")) as f:
    same_report(hsd.identify(START_B, [w("m20.csv"), w("m125.csv")],
                             free=["friction.viscous,friction.coulomb"],
                             max_iterations=4, threads=1)["report"],
                json.load(f))
# compare: one table per log, each set with the log's known mass.
cli = run("compare", "--experiments", w("exp.toml"), "--params", START_B)
mod = hsd.compare(None, [START_B], experiments=w("exp.toml"))["logs"]
assert [m["name"] for m in mod] == [w("m20.csv"), w("m125_mm.csv")]
for m in mod:
    assert "data: %s (%d samples, segments of %g s)\n%s\n" % (
        m["name"], len(m["t"]), m["report"]["segment_length_s"],
        m["table"]) in cli.stdout, (m["name"], m["table"], cli.stdout)
assert mod[0]["table"] != mod[1]["table"]
# The CLI's errors, word for word: a bad [[log]] key (the file's place
# named) and --per-log with one log.
with open(w("bad_exp.toml"), "w") as f:
    f.write('[[log]]\ndata = "m20.csv"\nsett = { "load.mass" = 20.0 }\n')
cli = run("identify", "--experiments", w("bad_exp.toml"), "--out",
          w("z.toml"), ok=(2,)).stderr.strip()[len("hsd identify: error: "):]
assert "sett" in cli and "bad_exp.toml:3" in cli, cli
expect_error(lambda: hsd.read_experiments(w("bad_exp.toml")), ValueError, cli)
expect_error(lambda: hsd.identify(None, experiments=w("bad_exp.toml")),
             ValueError, cli)
cli = run("identify", "--data", w("m20.csv"), "--per-log", "load.mass",
          "--out", w("z.toml"), ok=(2,))
expect_error(lambda: hsd.identify(None, w("m20.csv"), per_log=["load.mass"]),
             ValueError, cli.stderr.strip()[len("hsd identify: error: "):])

# A keyword's choices are the flag's.
expect_error(lambda: hsd.identify(None, w("short.csv"), loss="hubr"),
             ValueError, "loss must be one of 'none', 'huber', 'cauchy', not "
             "'hubr'")

# --- profile: the same points, the same CSV as hsd profile ------------
prof = ["--free", "friction.viscous,friction.coulomb", "--max-iterations",
        "4", "--threads", "1"]
cli = run("profile", "--params", TRUTH, "--data", w("short.csv"),
          "--parameter", "friction.viscous", "--points", "3", "--range",
          "640:660", "--out", w("profile.csv"), "--plot", w("profile.png"),
          "--quiet", *prof)
with open(w("profile.png"), "rb") as png:
    assert png.read(8) == b"\x89PNG\r\n\x1a\n"
mod = hsd.profile(TRUTH, w("short.csv"), "friction.viscous", points=3,
                  lower=640, upper=660,
                  free=["friction.viscous,friction.coulomb"],
                  max_iterations=4, threads=1)
with open(w("profile.csv")) as f:
    assert mod["csv"] == f.read(), mod["csv"]
assert list(mod["value"]) == [640, 650, 660], mod["value"]
assert mod["summary"] == cli.stdout.splitlines()[0], (mod["summary"],
                                                       cli.stdout)
# The 20 N s/m range lies inside the 95 % region (Wald +- 18 N s/m here):
# open on both sides, bounded by the range's ends.
assert mod["lower_open"] and mod["upper_open"], mod
assert (mod["lower95"], mod["upper95"]) == (640, 660), mod
cli = run("profile", "--data", w("short.csv"), "--parameter",
          "friction.viscous,friction.coulomb", "--out", w("p.csv"), ok=(2,))
expect_error(lambda: hsd.profile(None, w("short.csv"),
                                 "friction.viscous,friction.coulomb"),
             ValueError, cli.stderr.strip()[len("hsd profile: error: "):])

# The picture needs the profile it draws, and the script refuses a table
# that is not one, saying why, and draws nothing.
cli = run("profile", "--data", w("short.csv"), "--parameter",
          "friction.viscous", "--plot", w("p.png"), ok=(2,))
assert cli.stderr.strip() == \
    "hsd profile: error: --plot draws the profile it writes: give --out", \
    cli.stderr
with open(w("not_profile.csv"), "w") as f:
    f.write("friction.viscous,ok,cost\n640,1,3.5\n")
bad = subprocess.run(
    [sys.executable, os.path.join(SRC, "tools", "plot.py"), "profile",
     w("not_profile.csv"), w("bad.png"), "--estimate", "650", "--wald",
     "632:668", "--interval", "640:660", "--threshold", "1.92"],
    capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"))
assert bad.returncode == 1 and bad.stderr == (
    "plot.py: %s: not an hsd profile --out table: the columns must be "
    "KEY,ok,cost,delta,... (missing delta)\n" % w("not_profile.csv")), \
    (bad.returncode, bad.stderr)
assert not os.path.exists(w("bad.png"))

# --- export: loadable without a TOML reader ------------------------------
for fmt in ("json", "csv", "m"):
    run("export", "--params", w("cal.toml"), "--report", w("report.json"),
        "--format", fmt, "--out", w("cal." + fmt))
    with open(w("cal." + fmt)) as f:
        assert f.read() == hsd.export(w("cal.toml"), report=w("report.json"),
                                      format=fmt), fmt
with open(w("cal.json")) as f:
    j = json.load(f)
assert j["params"]["friction.viscous"] == calibrated["friction.viscous"]
assert j["fitted"] == ["friction.viscous", "friction.coulomb"], j["fitted"]
corr = np.array(j["correlation"])
cov = np.array(j["covariance"])
std = np.array([j["std"][k] for k in j["fitted"]])
assert np.allclose(np.diag(corr), 1.0, rtol=1e-12)
assert np.allclose(cov, np.outer(std, std) * corr, rtol=1e-15, atol=0)
table = pd.read_csv(w("cal.csv"))
row = table.set_index("key").loc["friction.viscous"]
assert row["value"] == calibrated["friction.viscous"]
assert row["cov_friction.viscous"] == std[0] ** 2 * corr[0, 0]
assert math.isnan(table.set_index("key").loc["cylinder.stroke", "std"])

# --- export --format mat: the json export's values in a MAT-file --------
mat_cli = run("export", "--params", w("cal.toml"), "--report",
              w("report.json"), "--format", "mat", "--out", w("cal.mat"),
              ok=(0, 2))
if mat_cli.returncode == 2:
    # A build without matio says so, in the module alike.
    expect_error(lambda: hsd.export(w("cal.toml"), format="mat"), ValueError,
                 mat_cli.stderr.strip()[len("hsd export: error: "):])
else:
    import scipy.io
    with open(w("cal.mat"), "rb") as f:
        assert f.read() == hsd.export(w("cal.toml"), report=w("report.json"),
                                      format="mat")
    m = scipy.io.loadmat(w("cal.mat"), simplify_cells=True)["hsd"]
    assert list(m) == ["params", "units", "std", "fitted", "correlation",
                       "covariance"], list(m)

    def same(a, b):  # json null is NaN in the MAT-file
        return (b is None and math.isnan(a)) or a == b

    for section in ("params", "units", "std"):
        assert list(m[section]) == [k.replace(".", "_") for k in j[section]]
        for k, v in j[section].items():
            assert same(m[section][k.replace(".", "_")], v), (section, k)
    assert list(m["fitted"]) == j["fitted"], m["fitted"]
    for name in ("correlation", "covariance"):
        assert m[name].shape == (2, 2), m[name]
        for r in range(2):
            for c in range(2):
                assert same(m[name][r, c], j[name][r][c]), (name, r, c)

# --- tune and verify ---------------------------------------------------
budget = ["--global-evals", "4", "--local-evals", "3", "--mass", "100",
          "--threads", "1"]
run("tune", "--params", TRUTH, "--out", w("gains.toml"), "--quiet", *budget,
    ok=(0, 1))
stages = []
mod = hsd.tune(TRUTH, global_evals=4, local_evals=3, mass=[100], threads=1,
               out=w("gains_py.toml"), progress=stages.append)
assert stages and stages[-1]["stage"] in ("global", "local"), stages
cli_gains = hsd.export(TRUTH, gains=w("gains.toml"), format="json")
if mat_cli.returncode == 0:
    run("export", "--params", TRUTH, "--gains", w("gains.toml"), "--format",
        "mat", "--out", w("gains.mat"))
    m = scipy.io.loadmat(w("gains.mat"), simplify_cells=True)["hsd"]
    for k, v in json.loads(cli_gains)["gains"].items():
        assert m["gains"][k.replace(".", "_")] == v, k
    assert "correlation" not in m and len(m["fitted"]) == 0, m
py_gains = hsd.export(TRUTH, gains=w("gains_py.toml"), format="json")
assert json.loads(cli_gains)["gains"] == json.loads(py_gains)["gains"]
assert json.loads(py_gains)["gains"]["controller.a1"] == mod["gains"]["a1"]
ver = hsd.verify(TRUTH, gains=w("gains.toml"), signal="step:amplitude=0.05",
                 duration=0.5)
assert abs(ver["x_p"][-1] - ver["x_ref"][-1]) < 5e-3, ver["x_p"][-1]
# With the CLI's default reference and a mass: the figures of its report,
# and its traces.
run("verify", "--plant", TRUTH, "--gains", w("gains.toml"), "--mass", "20",
    "--duration", "0.5", "--report", w("verify.json"), "--out",
    w("verify.csv"), "--quiet", ok=(0, 1))
with open(w("verify.json")) as f:
    cli = json.load(f)
ver = hsd.verify(TRUTH, gains=w("gains.toml"), mass=20, duration=0.5)
cli_run = cli["columns"][0]["runs"][0]
assert ver["reference"] == cli_run["reference"], (ver["reference"], cli_run)
for k in ("itae", "rms_error", "peak_u", "saturated_fraction", "steps"):
    assert ver["figures"][k] == cli_run[k], (k, ver["figures"][k], cli_run[k])
traces = pd.read_csv(w("verify.csv"), dtype=str)
for c in ("t", "x_ref", "u", "x_p", "p1"):
    assert [float(v) for v in traces[c]] == list(ver[c]), c

# --- bode ---------------------------------------------------------------
f = np.logspace(0, 2, 50)
b = hsd.bode(None, f=f, position=0.1)
assert abs(b["natural_frequency"] / b["formula_natural_frequency"] - 1) < 0.02
run("bode", "--position", "0.1", "--f-min", "1", "--f-max", "100",
    "--points", "50", "--out", w("bode.csv"))
cli = pd.read_csv(w("bode.csv"))
assert np.allclose(cli["x_p_mag_db_1"], 20 * np.log10(abs(b["x_p"])),
                   rtol=1e-9, atol=0)
# The closed loops of both controller families: T and S as the CLI's.
with open(w("pid.toml"), "w") as out:
    out.write("[controller]\nkp = 200\nki = 400\n")
for controller, gains in (("linearizing", w("gains.toml")),
                          ("pid", w("pid.toml"))):
    run("bode", "--position", "0.1", "--f-min", "1", "--f-max", "100",
        "--points", "50", "--controller", controller, "--gains", gains,
        "--out", w("bode_cl.csv"))
    cli = pd.read_csv(w("bode_cl.csv"))
    b = hsd.bode(None, f=f, position=0.1, controller=controller, gains=gains)
    for name in ("T", "S"):
        assert np.allclose(cli[name + "_mag_db_1"],
                           20 * np.log10(abs(b[name])), rtol=1e-9, atol=1e-9)
    assert 0 < b["bandwidth"] < 100, (controller, b["bandwidth"])
# Welch's estimate from a log beside the model, and the picture of both.
run("bode", "--params", TRUTH, "--data", w("short.csv"), "--segment", "256",
    "--out", w("bode_m.csv"), "--data-out", w("bode_d.csv"), "--plot",
    w("bode.png"))
cli = pd.read_csv(w("bode_d.csv"))
b = hsd.bode(TRUTH, f=f, data=w("short.csv"), segment=256)
assert np.allclose(cli["f_hz"], b["f_data"], rtol=1e-9, atol=0)
assert np.allclose(cli["coherence"], b["coherence"], rtol=1e-8, atol=1e-10)
assert np.allclose(cli["data_mag_db"], 20 * np.log10(abs(b["x_p_data"])),
                   rtol=1e-9, atol=1e-9)
with open(w("bode.png"), "rb") as png:
    assert png.read(8) == b"\x89PNG\r\n\x1a\n"
# Integral action: no error at low frequency.
b = hsd.bode(None, f=np.array([1e-4, 1e-3]), controller="pid",
             gains=w("pid.toml"))
assert abs(abs(b["T"][0]) - 1) < 1e-4, b["T"]
expect_error(lambda: hsd.bode(None, f=f, gains=w("pid.toml")), ValueError,
             run("bode", "--gains", w("pid.toml"), ok=(2,)).stderr.strip()
             [len("hsd bode: error: "):])
print("python_module: every binding matches the CLI")
