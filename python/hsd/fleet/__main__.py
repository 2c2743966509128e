"""python3 -m hsd.fleet run MANIFEST --out DIR [--scheduler tcp://HOST:8786]
[--workers N] | drift DIR [--fail-on-flag]. Exit codes: 0 done; 1 a row of
the table has an error, or a rig was flagged with --fail-on-flag; 2 bad
input or no scheduler."""

import argparse
import sys


def main(argv=None):
    p = argparse.ArgumentParser(prog="python3 -m hsd.fleet",
                                description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="calibrate every log of a manifest")
    r.add_argument("manifest", help="the fleet manifest (TOML, [[rig]])")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--scheduler", default=None,
                   help="a running Dask scheduler, e.g. tcp://HOST:8786; "
                        "default: a LocalCluster on this machine")
    r.add_argument("--workers", type=int, default=2,
                   help="LocalCluster worker processes (default 2)")
    d = sub.add_parser("drift", help="per-rig parameter trends over time")
    d.add_argument("folder", help="a run's output folder (its fleet.csv)")
    d.add_argument("--fail-on-flag", action="store_true",
                   help="exit 1 when a rig is flagged")
    a = p.parse_args(argv)
    from .manifest import ManifestError
    try:
        if a.command == "run":
            from .run import run
            if a.workers < 1:
                raise ManifestError("--workers must be at least 1")
            s = run(a.manifest, a.out, scheduler=a.scheduler,
                    workers=a.workers)
            return 1 if s["rows_with_error"] else 0
        from .drift import drift
        _, flagged, _ = drift(a.folder)
        return 1 if flagged and a.fail_on_flag else 0
    except (ManifestError, OSError) as e:  # OSError: no file, no scheduler
        print(f"hsd fleet: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
