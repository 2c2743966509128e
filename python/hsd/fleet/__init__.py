"""hsd.fleet: calibrate many rigs' logs on Dask distributed and track
their drift. python3 -m hsd.fleet run MANIFEST --out DIR [--scheduler
ADDRESS] and python3 -m hsd.fleet drift DIR; see manifest.py, run.py and
drift.py."""
