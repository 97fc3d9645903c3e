"""duav: the Python side of the ducted-fan altitude-control runner.

    import duav
    duav.state_t, duav.gains_t, ...      the LCM message types of lcmtypes/*.lcm (lcm-gen --python)
    from duav import lcmlog, columns, plot
    lcmlog.read_log(path)                a run.lcmlog (or an lcm-logger file) as numpy arrays
    columns.COLUMNS                      the telemetry field table (columns, units, LCM fields)
    plot                                 the paper's figures and column plots (command duav-plot)

The message modules (duav/<type>_t.py) are written by the package build (setup.py); every *_t
module found here is imported, so `from duav import state_t` works in an installed copy.
"""

import importlib as _importlib
import pathlib as _pathlib

__version__ = "0.1.0"


def _import_types():
    names = sorted(p.stem for p in _pathlib.Path(__file__).parent.glob("*_t.py"))
    if not names:
        raise ImportError(
            f"the duav LCM types are missing from {_pathlib.Path(__file__).parent}: install the "
            "package (`pip install .` or `pip install -e .` at the repository root), which runs "
            "lcm-gen on lcmtypes/*.lcm")
    types = {}
    for name in names:
        module = _importlib.import_module(f".{name}", __name__)
        types[name] = getattr(module, name)
    return types


MESSAGE_TYPES = _import_types()
globals().update(MESSAGE_TYPES)
__all__ = sorted(MESSAGE_TYPES) + ["MESSAGE_TYPES"]
