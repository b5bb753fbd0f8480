"""Imported by the FCCs' fork server (``ruav_sim.fcc_fork``) before it forks any: the FCC's modules, and its
compiled kernels loaded (or compiled under the lock, as ``ruav-fcc`` does), once for every FCC forked from it."""

from __future__ import annotations

import fcc.node

fcc.node.warm_up_kernels()
