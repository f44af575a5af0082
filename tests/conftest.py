"""One BLAS thread per test process (set before numpy is first imported; the children inherit it).

The suite runs as ``pytest -n 2`` on two cores: two workers, each with vehicles, emulators and Dask
workers of its own. OpenBLAS starts a thread per core in every one of them and those threads spin
while they wait, so on a busy machine the numerical tests fight their own BLAS threads: with one
other busy process, tests/autopilot/test_tickcheck.py took 22.0 s of wall time (26.0 s of CPU) with
OpenBLAS's default and 10.5 s with one thread. An explicit setting in the environment is kept.
"""

from __future__ import annotations

import os
import sys
import warnings

if "numpy" in sys.modules:  # imported before this file: its BLAS threads are already started
    warnings.warn("numpy was imported before tests/conftest.py: OPENBLAS_NUM_THREADS=1 does not apply to this "
                  "process", stacklevel=1)
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
