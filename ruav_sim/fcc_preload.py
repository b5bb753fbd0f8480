"""Imported by the FCCs' fork server (``ruav_sim.fcc_fork``) before it forks any: the FCC's modules, and its
compiled kernels loaded (or compiled under the lock, as ``ruav-fcc`` does), once for every FCC forked from it.

Also ruav-sim's own modules: multiprocessing runs the parent's main script again in every child (the console
script ``ruav-sim``, or ``tools/bench_scale.py``, whose imports are these), which without them here took each FCC
about 0.35 CPU s of imports. (Python 3.11's ``set_forkserver_preload(["__main__"])`` does not do it: the fork
server is never given the main module's path.)
"""

from __future__ import annotations

import fcc.node
import ruav_sim.runner  # noqa: F401 - see above

fcc.node.warm_up_kernels()
