"""One log's calibration, the task a Dask worker runs.

The worker only computes: it returns the calibrated file text, the report
and the fleet table's row, and the client writes them, so a worker killed
mid-task leaves no half-written output behind and Dask reruns it elsewhere.
"""

import time
import traceback


def _figure(v):
    return float("nan") if v is None else float(v)


def row_of(report):
    """The fleet table's figures of one calibration report."""
    row = {}
    for p in report["parameters"]:
        k = p["key"]
        row[k] = float(p["estimate"])
        row[k + ".std"] = _figure(p["std"])
        row[k + ".lower95"] = _figure(p["lower95"])
        row[k + ".upper95"] = _figure(p["upper95"])
    verdict = report["verdict"]
    row["reduced_chi2"] = _figure(verdict["reduced_chi2"])
    row["verdict"] = verdict["level"]
    for c in verdict["validation"]:
        row["fit_percent." + c["channel"]] = _figure(
            c["calibrated_fit_percent"])
    return row


def calibrate(spec):
    """Runs hsd.calibrate_log on spec (a dict the client built); never
    raises for a bad log, whose error becomes the result."""
    import hsd  # on the worker, from its own PYTHONPATH

    t0, cpu0 = time.monotonic(), time.process_time()
    result = {"hash": spec["hash"], "rig": spec["rig"], "log": spec["log"],
              "date": spec["date"], "name": spec["name"]}
    try:
        out = hsd.calibrate_log(
            spec["params"], spec["log"], validate=spec["validate"],
            holdout=spec["holdout"], set=spec["set"], free=spec["free"],
            starts=spec["starts"], seed=spec["seed"], threads=1,
            column=spec["columns"], separator=spec["separator"])
        result["toml"] = out["toml"]
        result["report"] = out["report"]
        result["row"] = row_of(out["report"])
        result["error"] = ""
    except Exception as e:  # noqa: BLE001: the row carries any failure
        result["error"] = f"{type(e).__name__}: {e}"
        result["error_kind"] = "log"
        result["traceback"] = traceback.format_exc()
    result["seconds"] = time.monotonic() - t0
    result["cpu_seconds"] = time.process_time() - cpu0
    return result
