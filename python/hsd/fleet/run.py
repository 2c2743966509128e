"""python -m hsd.fleet run: every log of a manifest calibrated as one Dask
task, on a LocalCluster (the default) or a running scheduler, results
written as they finish, and the fleet table written from them.

Output folder:
    rigs/RIG/LOG/calibrated.toml, report.json   per log (as hsd calibrate)
    rigs/RIG/LOG/result.json                    the row, its content hash
    fleet.csv (and fleet.parquet with pyarrow)  one row per (rig, log)
    run.json                                    counts and times of the run
"""

import csv
import hashlib
import json
import math
import os
import sys
import time

from . import manifest as manifest_mod
from . import task

ID_COLUMNS = ["rig", "log", "date"]
TAIL_COLUMNS = ["reduced_chi2", "verdict"]
STATS = ["", ".std", ".lower95", ".upper95"]


def _write_atomically(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def _sha256_file(path, h):
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)


def content_hash(spec, version):
    """SHA-256 of the log's, the validation log's and the parameter file's
    bytes, the tool version and the options that change the result."""
    h = hashlib.sha256()
    for path in (spec["log"], spec["validate"], spec["params"]):
        h.update(b"file:" if path else b"none:")
        if path:
            _sha256_file(path, h)
    options = {k: spec[k] for k in ("holdout", "set", "free", "starts", "seed",
                                    "columns", "separator")}
    options["validate"] = bool(spec["validate"])
    h.update(json.dumps(options, sort_keys=True).encode())
    h.update(version.encode())
    return h.hexdigest()


def build_specs(rigs, options, base, version):
    """One task spec per log, in manifest order."""
    specs = []
    for rig in rigs:
        used = set()
        logs = rig["logs"]
        for k, log in enumerate(logs):
            stem = os.path.splitext(os.path.basename(log["path"]))[0]
            name, n = stem, 2
            while name in used:
                name, n = f"{stem}-{n}", n + 1
            used.add(name)
            validate = ""
            if rig["validate"] == "next" and k + 1 < len(logs):
                validate = logs[k + 1]["path"]
            spec = {"rig": rig["name"], "log": log["path"],
                    "log_label": os.path.relpath(log["path"], base),
                    "date": log["date"], "name": name,
                    "params": rig["params"], "validate": validate,
                    "holdout": options["holdout"], "set": rig["set"],
                    "free": rig["free"], "starts": options["starts"],
                    "seed": options["seed"], "columns": rig["columns"],
                    "separator": rig["separator"]}
            spec["hash"] = content_hash(spec, version)
            specs.append(spec)
    return specs


def _folder(out, spec):
    return os.path.join(out, "rigs", spec["rig"], spec["name"])


def previous_result(out, spec):
    """The stored result of an identical task, or None."""
    path = os.path.join(_folder(out, spec), "result.json")
    try:
        with open(path, encoding="utf-8") as f:
            r = json.load(f)
    except (OSError, ValueError):
        return None
    # A log that failed on its own fails again; a task the cluster lost
    # (a worker killed more often than the scheduler allows) runs again.
    if r.get("hash") != spec["hash"] or r.get("error_kind") == "cluster":
        return None
    return r


def store(out, spec, result):
    folder = _folder(out, spec)
    if not result.get("error"):
        _write_atomically(os.path.join(folder, "calibrated.toml"),
                          result["toml"])
        _write_atomically(os.path.join(folder, "report.json"),
                          json.dumps(result["report"], indent=2) + "\n")
    keep = {k: result.get(k) for k in ("hash", "rig", "date", "name",
                                       "error", "error_kind", "row",
                                       "seconds", "cpu_seconds")}
    keep["log"] = spec["log_label"]
    _write_atomically(os.path.join(folder, "result.json"),
                      json.dumps(keep, indent=2) + "\n")
    return keep


def table(results, param_order):
    """fleet.csv's header and rows: rig, log, date, KEY, KEY.std,
    KEY.lower95, KEY.upper95 per fitted parameter (parameter table order),
    reduced_chi2, verdict, fit_percent.CHANNEL per channel, error."""
    fitted, channels = set(), []
    for r in results:
        for k in (r.get("row") or {}):
            if k.startswith("fit_percent."):
                if k not in channels:
                    channels.append(k)
            elif k not in TAIL_COLUMNS and not k.endswith(
                    (".std", ".lower95", ".upper95")):
                fitted.add(k)
    keys = [k for k in param_order if k in fitted]
    keys += sorted(fitted - set(keys))
    header = ID_COLUMNS + [k + s for k in keys for s in STATS]
    header += TAIL_COLUMNS + channels + ["error"]
    rows = []
    for r in results:
        row = dict(r.get("row") or {})
        row.update(rig=r["rig"], log=r["log"], date=r["date"],
                   error=r.get("error") or "")
        rows.append([row.get(c, "") for c in header])
    return header, rows


def _cell(v):
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return v


def write_table(out, header, rows):
    path = os.path.join(out, "fleet.csv")
    tmp = path + ".tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in rows:
            w.writerow([_cell(v) for v in row])
    os.replace(tmp, path)
    written = [path]
    try:
        import pyarrow  # noqa: F401
        import pandas
    except ImportError:
        return written
    frame = pandas.DataFrame(rows, columns=header)
    for c in header:
        if c not in ("rig", "log", "date", "verdict", "error"):
            frame[c] = pandas.to_numeric(frame[c], errors="coerce")
    frame.to_parquet(os.path.join(out, "fleet.parquet"), index=False)
    written.append(os.path.join(out, "fleet.parquet"))
    return written


class ProgressLine:
    """done / running / failed, elapsed and estimated remaining time."""

    def __init__(self, total, skipped, stream=sys.stderr):
        self.total, self.skipped, self.stream = total, skipped, stream
        self.done = self.failed = 0
        self.t0 = time.monotonic()

    def line(self, running):
        computed = self.done + self.failed
        left = self.total - self.skipped - computed
        elapsed = time.monotonic() - self.t0
        eta = "?" if computed == 0 else f"{elapsed / computed * left:.0f} s"
        width = 20
        filled = int(width * (self.skipped + computed) / max(self.total, 1))
        return (f"hsd fleet: [{'#' * filled}{'.' * (width - filled)}] "
                f"{self.skipped + computed}/{self.total}: "
                f"{self.done} done, {running} running, {self.failed} failed, "
                f"{self.skipped} skipped; elapsed {elapsed:.0f} s, "
                f"remaining ~{eta}")

    def show(self, running):
        print(self.line(running), file=self.stream, flush=True)


def _dashboard(client):
    services = client.scheduler_info().get("services", {})
    if "dashboard" not in services:
        return None
    return client.dashboard_link


def connect(scheduler, workers):
    """A Client of the scheduler, or of a LocalCluster of worker processes
    (one thread each: a calibration runs on one core)."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                           processes=True, dashboard_address=":0")
    return Client(cluster), cluster


def run(manifest_path, out, scheduler=None, workers=2, stream=sys.stderr):
    """Calibrates every log of the manifest; returns run.json's dict."""
    import hsd
    from distributed import as_completed

    rigs, options = manifest_mod.load(manifest_path)
    base = os.path.dirname(os.path.abspath(manifest_path))
    specs = build_specs(rigs, options, base, hsd.__version__)
    os.makedirs(out, exist_ok=True)
    results = [previous_result(out, s) for s in specs]
    todo = [i for i, r in enumerate(results) if r is None]
    progress = ProgressLine(len(specs), len(specs) - len(todo), stream)
    t0 = time.monotonic()
    client = cluster = None
    try:
        if todo:
            client, cluster = connect(scheduler, workers)
            link = _dashboard(client)
            n = len(client.scheduler_info().get("workers", {}))
            print(f"hsd fleet: {len(todo)} of {len(specs)} logs to calibrate "
                  f"on {scheduler or 'a LocalCluster'} ({n} workers); "
                  + (f"dashboard: {link}" if link else
                     "no dashboard (it needs bokeh)"),
                  file=stream, flush=True)
            futures = {}
            for i in todo:
                # The key is the content hash: identical work is one task.
                f = client.submit(task.calibrate, specs[i], retries=2,
                                  key="hsd-fleet-" + specs[i]["hash"],
                                  pure=False)
                futures[f] = i
            for f in as_completed(futures):
                i = futures[f]
                try:
                    result = f.result()
                except Exception as e:  # noqa: BLE001: e.g. KilledWorker
                    result = {"hash": specs[i]["hash"],
                              "error": f"{type(e).__name__}: {e}",
                              "error_kind": "cluster"}
                result.update(rig=specs[i]["rig"], date=specs[i]["date"],
                              name=specs[i]["name"])
                results[i] = store(out, specs[i], result)
                if results[i]["error"]:
                    progress.failed += 1
                    print(f"hsd fleet: {specs[i]['rig']} "
                          f"{specs[i]['log_label']}: {results[i]['error']}",
                          file=stream, flush=True)
                else:
                    progress.done += 1
                left = len(todo) - progress.done - progress.failed
                progress.show(min(left, sum(
                    len(v) > 0 for v in client.processing().values())))
        else:
            progress.show(0)
    finally:
        done = [r for r in results if r is not None]
        header, rows = table(done, [p["key"] for p in hsd.param_table()])
        written = write_table(out, header, rows)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    summary = {"logs": len(specs), "computed": len(todo),
               "skipped": len(specs) - len(todo), "done": progress.done,
               "failed": progress.failed,
               "rows_with_error": sum(bool(r.get("error")) for r in done),
               "wall_time_s": time.monotonic() - t0,
               "scheduler": scheduler or "LocalCluster",
               "version": hsd.__version__, "files": written}
    _write_atomically(os.path.join(out, "run.json"),
                      json.dumps(summary, indent=2) + "\n")
    print(f"hsd fleet: wrote {', '.join(written)} ({summary['done']} "
          f"calibrated, {summary['failed']} failed, {summary['skipped']} "
          f"unchanged) in {summary['wall_time_s']:.1f} s", file=stream,
          flush=True)
    return summary
