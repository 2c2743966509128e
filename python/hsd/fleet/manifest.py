"""The fleet manifest: one [[rig]] table per rig, read with tomllib.

    [[rig]]
    name = "axis-07"                  # the rig's name in fleet.csv
    params = "axis07_start.toml"      # its start parameter file
    logs = ["logs/axis07/*.csv"]      # paths or globs, sorted by date
    dates = ["2026-12-01", ...]       # optional, one per log (ISO 8601)
    columns = { t = "time_ms:ms", x_p = "pos:mm" }   # as --column
    separator = ";"                   # as --separator
    set = { "load.mass" = 30.0 }      # known values (SI), as --set
    free = ["leakage.internal"]       # optional, as --free
    validate = "holdout"              # or "next": the rig's next log

Relative paths are relative to the manifest. A log's date is its dates
entry, else the first ISO date in its '#' header lines, else its file
time (UTC). Optional top-level keys: holdout (the held-back fraction of a
log's time span, 0.25) and the defaults of free, starts and seed.
"""

import datetime
import glob
import os
import re
import tomllib

RIG_KEYS = {"name", "params", "logs", "dates", "columns", "separator", "set",
            "free", "validate"}
TOP_KEYS = {"rig", "holdout", "free", "starts", "seed"}
_DATE = re.compile(r"\d{4}-\d{2}-\d{2}(?:[T ]\d{2}:\d{2}(?::\d{2})?)?")


class ManifestError(ValueError):
    """A manifest that cannot be run; the message names the file and rig."""


def _iso(value, where):
    try:
        d = datetime.datetime.fromisoformat(str(value).replace(" ", "T"))
    except ValueError:
        raise ManifestError(f"{where}: '{value}' is not an ISO 8601 date")
    return d.isoformat()


def header_date(path):
    """The first ISO date in the log's leading '#' comment lines."""
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        for line in f:
            if not line.strip():
                continue
            if not line.lstrip().startswith("#"):
                break
            m = _DATE.search(line)
            if m:
                return _iso(m.group(0), path)
    return None


def log_date(path, given):
    if given is not None:
        return given
    d = header_date(path)
    if d is not None:
        return d
    t = os.stat(path).st_mtime
    return datetime.datetime.fromtimestamp(
        t, datetime.timezone.utc).replace(tzinfo=None).isoformat()


def _str_list(v, where):
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise ManifestError(f"{where} must be a string or a list of strings")
    return v


def load(path):
    """The manifest as a list of rigs, each a dict with name, params, logs
    (dicts path, date, sorted by date), columns (--column texts), separator,
    set (--set texts), free, validate; plus the top-level options."""
    with open(path, "rb") as f:
        try:
            doc = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ManifestError(f"{path}: {e}")
    base = os.path.dirname(os.path.abspath(path))
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise ManifestError(f"{path}: unknown key '{sorted(unknown)[0]}' "
                            f"(known: {', '.join(sorted(TOP_KEYS))})")
    rigs_in = doc.get("rig")
    if not isinstance(rigs_in, list) or not rigs_in:
        raise ManifestError(f"{path}: no [[rig]] table")
    options = {"holdout": float(doc.get("holdout", 0.25)),
               "starts": int(doc.get("starts", 1)),
               "seed": int(doc.get("seed", 1))}
    default_free = _str_list(doc.get("free", []), f"{path}: free")

    def resolve(p):
        return os.path.normpath(os.path.join(base, os.path.expanduser(p)))

    rigs, names = [], set()
    for i, r in enumerate(rigs_in):
        where = f"{path}: rig {i + 1}"
        if "name" not in r:
            raise ManifestError(f"{where}: needs a name")
        name = str(r["name"])
        where = f"{path}: rig '{name}'"
        if name in names:
            raise ManifestError(f"{where}: a second rig of that name")
        names.add(name)
        unknown = set(r) - RIG_KEYS
        if unknown:
            raise ManifestError(f"{where}: unknown key '{sorted(unknown)[0]}'"
                                f" (known: {', '.join(sorted(RIG_KEYS))})")
        if "params" not in r:
            raise ManifestError(f"{where}: needs params (a parameter file)")
        params = resolve(r["params"])
        if not os.path.isfile(params):
            raise ManifestError(f"{where}: no parameter file {params}")
        paths = []
        for pattern in _str_list(r.get("logs", []), f"{where}: logs"):
            full = resolve(pattern)
            if glob.has_magic(full):
                hits = sorted(glob.glob(full))
                if not hits:
                    raise ManifestError(f"{where}: no log matches {pattern}")
                paths += hits
            elif os.path.isfile(full):
                paths.append(full)
            else:
                raise ManifestError(f"{where}: no log {full}")
        if not paths:
            raise ManifestError(f"{where}: no logs")
        dates = r.get("dates")
        if dates is not None:
            dates = _str_list(dates, f"{where}: dates")
            if len(dates) != len(paths):
                raise ManifestError(f"{where}: {len(dates)} dates for "
                                    f"{len(paths)} logs")
            dates = [_iso(d, where) for d in dates]
        logs = [{"path": p,
                 "date": log_date(p, dates[k] if dates else None)}
                for k, p in enumerate(paths)]
        logs.sort(key=lambda g: (g["date"], g["path"]))
        columns = r.get("columns", {})
        if not isinstance(columns, dict):
            raise ManifestError(f"{where}: columns must be a table")
        sets = r.get("set", {})
        if not isinstance(sets, dict):
            raise ManifestError(f"{where}: set must be a table")
        validate = r.get("validate", "holdout")
        if validate not in ("holdout", "next"):
            raise ManifestError(f"{where}: validate must be 'holdout' or "
                                f"'next', not '{validate}'")
        rigs.append({
            "name": name,
            "params": params,
            "logs": logs,
            "columns": [f"{k}={v}" for k, v in columns.items()],
            "separator": str(r.get("separator", "")),
            "set": [f"{k}={float(v)!r}" for k, v in sets.items()],
            "free": _str_list(r.get("free", default_free), f"{where}: free"),
            "validate": validate,
        })
    return rigs, options
