#!/usr/bin/python3
"""python3 -m hsd.fleet end to end: 3 emulated rigs over 4 days, one with
internal leakage growing by a known 1e-12 m^3/(s Pa) per day.

  1. run on a LocalCluster (2 worker processes): every row, the table's
     layout, the estimates against the truth and against hsd identify on
     the same training window, a bad log as a row with its error;
  2. drift: the leaking rig flagged, the other two not;
  3. a rerun computes nothing; the content hash sees a changed byte;
  4. a separately started dask-scheduler and two dask-worker processes
     through --scheduler, one worker killed after the first result: every
     row again, with the LocalCluster run's numbers.

Usage: fleet_test.py HSD_CLI WORKDIR. Exit 77 (skipped) when
distributed is not importable.
"""

import csv
import datetime
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time

SKIP = 77
try:
    import distributed  # noqa: F401
except ImportError as e:
    print(f"fleet_test: skipped: distributed is not importable ({e}); "
          "install python3-distributed", file=sys.stderr)
    sys.exit(SKIP)

import hsd
from hsd.fleet import run as fleet_run

HSD, WORK = sys.argv[1], os.path.abspath(sys.argv[2])
FREE = ["leakage.internal", "friction.viscous", "fluid.bulk_modulus"]
# 2 s at 1 kHz: a hold under a load step (leakage, bulk modulus) and a
# multisine (friction, bulk modulus) to fit on, a second multisine with a
# load step in the held-back quarter.
EXCITATION = ("p2p:from=0.05,to=0.1,move_time=0.3 for 0.4 then hold for 0.5 "
              "then multisine:amplitude=0.02,offset=0.1,f_min=1,f_max=8,"
              "count=8,seed=3 for 0.6 then multisine:amplitude=0.02,"
              "offset=0.1,f_min=1,f_max=6,count=6,seed=7 for 0.5")
FORCE = "steps:times=0.5;1.6,levels=2000;-1500"
DAYS = 4
LEAK0, LEAK_PER_DAY = 1e-12, 1e-12
failures = []
procs = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print(f"FAIL: {what}", file=sys.stderr)


def generate(jobs):
    """hsd generate for each (args, out), two at a time."""
    running = []
    for args, out in jobs:
        running.append(subprocess.Popen(
            [HSD, "generate", "--quiet", "--excitation", EXCITATION,
             "--force", FORCE, "--extra", "force", "--out", out] + args))
        if len(running) == 2:
            for p in running:
                assert p.wait() == 0, p.args
            running = []
    for p in running:
        assert p.wait() == 0, p.args


def write_fleet():
    """Logs and the manifest: axis-a leaks more each day (dates listed),
    axis-b's dates are in its headers (plus a bad log), axis-c is logged in
    ms and bar with ';' and its dates are the file times."""
    if os.path.exists(WORK):
        shutil.rmtree(WORK)
    for d in ("a", "b", "c"):
        os.makedirs(os.path.join(WORK, "logs", d))
    jobs = []
    for k in range(DAYS):
        leak = LEAK0 + LEAK_PER_DAY * k
        jobs.append((["--set", f"leakage.internal={leak!r}",
                      "--seed", str(10 + k)],
                     os.path.join(WORK, "logs", "a", f"day{k}.csv")))
        jobs.append((["--seed", str(20 + k), "--comment",
                      f"bench B, logged 2026-12-0{k + 1} 06:00:00"],
                     os.path.join(WORK, "logs", "b", f"run{k}.csv")))
        jobs.append((["--set", "load.mass=30", "--seed", str(30 + k),
                      "--column", "t=time_ms:ms", "--column", "p1=pA:bar",
                      "--column", "p2=pB:bar", "--separator", ";"],
                     os.path.join(WORK, "logs", "c", f"c{k}.csv")))
    generate(jobs)
    for k in range(DAYS):
        t = datetime.datetime(2026, 12, 1 + k, 7, 0,
                              tzinfo=datetime.timezone.utc).timestamp()
        os.utime(os.path.join(WORK, "logs", "c", f"c{k}.csv"), (t, t))
    with open(os.path.join(WORK, "logs", "b", "broken.csv"), "w") as f:
        f.write("# logged 2026-12-05\nt,u\n0,0\n0.001,0\n")
    hsd.save_params({}, os.path.join(WORK, "start.toml"))
    hsd.save_params({"load.mass": 30.0}, os.path.join(WORK, "start_c.toml"))
    dates = ", ".join(f'"2026-12-0{k + 1}"' for k in range(DAYS))
    with open(os.path.join(WORK, "fleet.toml"), "w") as f:
        f.write(f"""free = {json.dumps(FREE)}

[[rig]]
name = "axis-a"
params = "start.toml"
logs = ["logs/a/day*.csv"]
dates = [{dates}]

[[rig]]
name = "axis-b"
params = "start.toml"
logs = ["logs/b/run*.csv", "logs/b/broken.csv"]

[[rig]]
name = "axis-c"
params = "start_c.toml"
logs = ["logs/c/*.csv"]
columns = {{ t = "time_ms:ms", p1 = "pA:bar", p2 = "pB:bar" }}
separator = ";"
set = {{ "load.mass" = 30.0 }}
""")


def fleet(args, **kw):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "hsd.fleet"] + args,
                          capture_output=True, text=True, env=env, **kw)


def read_csv(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        return header, [dict(zip(header, row)) for row in r]


def expected_header():
    keys = [p["key"] for p in hsd.param_table() if p["key"] in FREE]
    h = ["rig", "log", "date"]
    for k in keys:
        h += [k, k + ".std", k + ".lower95", k + ".upper95"]
    return h + ["reduced_chi2", "verdict", "fit_percent.x_p",
                "fit_percent.p1", "fit_percent.p2", "error"]


def check_table(out, label):
    header, rows = read_csv(os.path.join(out, "fleet.csv"))
    check(header == expected_header(), f"{label}: header {header}")
    check(len(rows) == 3 * DAYS + 1, f"{label}: {len(rows)} rows")
    bad = [r for r in rows if r["error"]]
    check(len(bad) == 1 and bad[0]["log"] == "logs/b/broken.csv"
          and "x_p" in bad[0]["error"],
          f"{label}: the bad log's row: {[(r['log'], r['error']) for r in bad]}")
    for r in rows:
        if r["error"]:
            continue
        folder = os.path.join(out, "rigs", r["rig"],
                              os.path.splitext(os.path.basename(r["log"]))[0])
        check(os.path.isfile(os.path.join(folder, "calibrated.toml")) and
              os.path.isfile(os.path.join(folder, "report.json")),
              f"{label}: {folder} has the calibrated file and report")
        check(r["verdict"] in ("usable", "usable with reservations",
                               "not to be used"), f"{label}: {r['verdict']}")
        # Segments started from the data on 0.5 s of multisine: the
        # calibrated model tracks most of the motion (the channel's fit
        # of a model missing the leakage or friction is far lower).
        check(float(r["fit_percent.x_p"]) > 50,
              f"{label}: {r['rig']} {r['log']} x_p fit {r['fit_percent.x_p']}")
    return rows


def check_estimates(rows):
    """The truth within 5 % (the estimates' std is below 1 %) and inside
    the 95 % interval widened to 5 standard deviations."""
    a = sorted((r for r in rows if r["rig"] == "axis-a"),
               key=lambda r: r["date"])
    check([r["date"][:10] for r in a] ==
          [f"2026-12-0{k + 1}" for k in range(DAYS)], "axis-a dates")
    for k, r in enumerate(a):
        truth = LEAK0 + LEAK_PER_DAY * k
        est, std = float(r["leakage.internal"]), float(
            r["leakage.internal.std"])
        check(abs(est / truth - 1) < 0.05 and abs(est - truth) < 5 * std
              or abs(est / truth - 1) < 0.01,
              f"axis-a day {k}: leakage {est} +- {std}, truth {truth}")
        check(float(r["leakage.internal.lower95"]) < est <
              float(r["leakage.internal.upper95"]), "interval around estimate")
    b = [r for r in rows if r["rig"] == "axis-b" and not r["error"]]
    check(sorted(r["date"] for r in b) ==
          [f"2026-12-0{k + 1}T06:00:00" for k in range(DAYS)],
          f"axis-b header dates {[r['date'] for r in b]}")
    c = [r for r in rows if r["rig"] == "axis-c"]
    check(sorted(r["date"] for r in c) ==
          [f"2026-12-0{k + 1}T07:00:00" for k in range(DAYS)],
          f"axis-c file-time dates {[r['date'] for r in c]}")
    for r in b + c:
        check(abs(float(r["leakage.internal"]) / LEAK0 - 1) < 0.05,
              f"{r['rig']} {r['log']}: leakage {r['leakage.internal']}")


def check_against_cli(rows):
    """axis-a's day-2 estimates equal hsd identify's on the same training
    window (the first three quarters of the time span), to the last bit."""
    log = os.path.join(WORK, "logs", "a", "day2.csv")
    with open(log) as f:
        t = [float(line.split(",")[0]) for line in f.readlines()[1:]]
    split = t[0] + 0.75 * (t[-1] - t[0])
    out = os.path.join(WORK, "cli_identify.toml")
    p = subprocess.run([HSD, "identify", "--quiet", "--params",
                        os.path.join(WORK, "start.toml"), "--data", log,
                        "--window", f"0:{split!r}", "--free", ",".join(FREE),
                        "--threads", "1", "--out", out], capture_output=True,
                       text=True)
    check(p.returncode == 0, f"hsd identify: {p.stderr}")
    cli = hsd.load_params(out)
    row = next(r for r in rows if r["log"] == "logs/a/day2.csv")
    for k in FREE:
        check(float(row[k]) == cli[k], f"{k}: fleet {row[k]}, CLI {cli[k]}")


def check_drift(out):
    p = fleet(["drift", out])
    print(p.stdout, end="")
    check(p.returncode == 0, f"drift exit {p.returncode}: {p.stderr}")
    check("axis-a flagged" in p.stdout and "axis-b flagged" not in p.stdout
          and "axis-c flagged" not in p.stdout, "only axis-a flagged")
    check(os.path.isfile(os.path.join(out, "drift_axis-a.png")), "plot")
    check(not os.path.exists(os.path.join(out, "drift_axis-b.png")),
          "no plot for axis-b")
    _, rows = read_csv(os.path.join(out, "drift.csv"))
    flagged = {(r["rig"], r["key"]) for r in rows if r["flagged"] == "True"}
    check(("axis-a", "leakage.internal") in flagged, f"flagged {flagged}")
    a = next(r for r in rows
             if r["rig"] == "axis-a" and r["key"] == "leakage.internal")
    slope = float(a["slope_per_day"])
    check(abs(slope / LEAK_PER_DAY - 1) < 0.05,
          f"axis-a leakage slope {slope} per day, truth {LEAK_PER_DAY}")
    check(p.stdout.count("FLAGGED") == len(flagged), "one line per flag")


def check_rerun(out):
    t0 = time.monotonic()
    p = fleet(["run", os.path.join(WORK, "fleet.toml"), "--out", out])
    with open(os.path.join(out, "run.json")) as f:
        s = json.load(f)
    check(p.returncode == 1, f"rerun exit {p.returncode}: the bad log's row")
    check(s["computed"] == 0 and s["skipped"] == 3 * DAYS + 1,
          f"rerun computed {s['computed']}, skipped {s['skipped']}")
    check("LocalCluster" not in p.stderr.split("\n")[0],
          f"rerun started no cluster: {p.stderr}")
    print(f"fleet_test: rerun {time.monotonic() - t0:.1f} s")
    # A misspelt key is bad input, named with its rig.
    bad = os.path.join(WORK, "bad.toml")
    with open(bad, "w") as f:
        f.write('[[rig]]\nname = "x"\nparams = "start.toml"\n'
                'logs = ["logs/a/day0.csv"]\ncolums = { t = "t:s" }\n')
    p = fleet(["run", bad, "--out", os.path.join(WORK, "out_bad")])
    check(p.returncode == 2 and p.stderr.strip() ==
          f"hsd fleet: error: {bad}: rig 'x': unknown key 'colums' (known: "
          "columns, dates, free, logs, name, params, separator, set, "
          "validate)", f"bad manifest: {p.returncode} {p.stderr}")
    # A changed byte of the log, the start file or the version changes
    # the hash.
    rigs, options = fleet_run.manifest_mod.load(
        os.path.join(WORK, "fleet.toml"))
    spec = fleet_run.build_specs(rigs, options, WORK, hsd.__version__)[0]
    h = spec["hash"]
    check(fleet_run.content_hash(spec, hsd.__version__ + "x") != h,
          "the version is hashed")
    copy = os.path.join(WORK, "copy.csv")
    with open(spec["log"], "rb") as f:
        data = bytearray(f.read())
    data[-2] ^= 1
    with open(copy, "wb") as f:
        f.write(data)
    check(fleet_run.content_hash(dict(spec, log=copy), hsd.__version__) != h,
          "the log's bytes are hashed")


def start(args, **kw):
    p = subprocess.Popen(args, start_new_session=True, **kw)
    procs.append(p)
    return p


def scheduler_run(local_rows):
    """dask-scheduler + two dask-worker processes; one worker killed once
    the first result is in."""
    sched_file = os.path.join(WORK, "scheduler.json")
    bindir = os.path.dirname(sys.executable)
    log = open(os.path.join(WORK, "cluster.log"), "w")
    start([os.path.join(bindir, "dask-scheduler"), "--host", "127.0.0.1",
           "--port", "0", "--dashboard-address", "127.0.0.1:0",
           "--scheduler-file", sched_file],
          stdout=log, stderr=log)
    deadline = time.monotonic() + 60
    while not os.path.exists(sched_file) and time.monotonic() < deadline:
        time.sleep(0.1)
    with open(sched_file) as f:
        address = json.load(f)["address"]
    workers = [start([os.path.join(bindir, "dask-worker"), "--scheduler-file",
                      sched_file, "--nthreads", "1", "--no-nanny",
                      "--dashboard-address", "127.0.0.1:0",
                      "--host", "127.0.0.1"],
                     stdout=log, stderr=log) for _ in range(2)]
    from distributed import Client
    with Client(address, timeout=60) as c:
        c.wait_for_workers(2, timeout=60)
    out = os.path.join(WORK, "out_scheduler")
    run = start([sys.executable, "-m", "hsd.fleet", "run",
                 os.path.join(WORK, "fleet.toml"), "--out", out,
                 "--scheduler", address],
                stderr=subprocess.PIPE, text=True)
    killed_at, lines = None, []
    for line in run.stderr:
        lines.append(line)
        if killed_at is None and " done, " in line and "1 done" in line:
            workers[0].send_signal(signal.SIGKILL)
            killed_at = line.split("]")[1].split(":")[0].strip()
    rc = run.wait()
    text = "".join(lines)
    print(text, end="")
    check(rc == 1, f"--scheduler run exit {rc} (1: one bad log)")
    check(f"on {address}" in text, "the run names the scheduler")
    check(killed_at is not None and int(killed_at.split("/")[0]) < 3 * DAYS,
          f"a worker killed mid-run (at {killed_at})")
    # The scheduler's log line for the killed worker: it had work.
    log.flush()
    with open(os.path.join(WORK, "cluster.log")) as f:
        removed = [line for line in f if "Remove worker <WorkerState" in line]
    check(removed and "processing: 0>" not in removed[0],
          f"the killed worker had tasks: {removed[:1]}")
    rows = check_table(out, "--scheduler")
    key = lambda r: (r["rig"], r["log"])  # noqa: E731
    local = {key(r): r for r in local_rows}
    for r in rows:
        if not r["error"]:
            check(all(r[k] == local[key(r)][k] for k in FREE),
                  f"{key(r)}: the LocalCluster run's estimates")


def main():
    t0 = time.monotonic()
    write_fleet()
    print(f"fleet_test: generated in {time.monotonic() - t0:.1f} s")
    out = os.path.join(WORK, "out_local")
    t1 = time.monotonic()
    p = fleet(["run", os.path.join(WORK, "fleet.toml"), "--out", out])
    print(p.stderr, end="")
    print(f"fleet_test: LocalCluster run {time.monotonic() - t1:.1f} s")
    check(p.returncode == 1, f"run exit {p.returncode} (1: one bad log)")
    check("a LocalCluster (2 workers)" in p.stderr, "LocalCluster line")
    bars = [x for x in p.stderr.split("\n") if x.startswith("hsd fleet: [")]
    check(len(bars) == 3 * DAYS + 1 and bars[-1].startswith(
        f"hsd fleet: [{'#' * 20}] 13/13: 12 done, 0 running, 1 failed, "
        "0 skipped; elapsed "), f"the last progress line: {bars[-1:]}")
    rows = check_table(out, "LocalCluster")
    check_estimates(rows)
    check_against_cli(rows)
    check_drift(out)
    check_rerun(out)
    t2 = time.monotonic()
    scheduler_run(rows)
    print(f"fleet_test: scheduler run {time.monotonic() - t2:.1f} s, "
          f"total {time.monotonic() - t0:.1f} s")


try:
    main()
finally:
    for p in reversed(procs):
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()
if failures:
    print(f"fleet_test: {len(failures)} failures", file=sys.stderr)
    sys.exit(1)
print("fleet_test: ok")
