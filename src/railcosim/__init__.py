"""railcosim: co-simulation of rail vehicles from exchangeable FMI 2.0 Co-Simulation units."""

import time as _time

__version__ = "0.1.0"

STARTED = _time.perf_counter()
"""When the package was first imported: a command's end-to-end time counts from here (the interpreter's own
start, some 20 ms, before it)."""
