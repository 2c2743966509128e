"""hsd: the hydraulic servo drive toolkit from Python.

The functions are the toolkit's libraries (the extension hsd._hsd), called
with the options of the CLI command of the same name; parameters are a file
path, a dict keyed by TOML keys (the rest nominal) or None (nominal), logs a
CSV path or a dict of numpy arrays keyed by channel (t, u, x_p, p1, p2, ...,
SI units). Errors raise ValueError (bad input) or RuntimeError (a run that
failed) with the CLI's messages.
"""

from ._hsd import (  # noqa: F401
    ParamFileError,
    __version__,
    bode,
    calibrate_log,
    check,
    compare,
    export,
    identify,
    load_params,
    param_table,
    profile,
    read_experiments,
    save_params,
    simulate,
    tune,
    verify,
)
