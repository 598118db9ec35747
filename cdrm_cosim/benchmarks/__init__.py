"""Benchmarks run by ``cdrm-cosim bench TARGET``: printed tables, never pass/fail.

Each module has ``add_arguments(parser)`` and ``run(args)`` returning JSON-able rows.
"""

from cdrm_cosim.benchmarks import fmu_step, inverse_dynamics, orchestrator

TARGETS = {
    "inverse-dynamics": inverse_dynamics,
    "fmus": fmu_step,
    "orchestrator": orchestrator,
}
