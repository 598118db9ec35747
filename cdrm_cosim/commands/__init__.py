"""Sub-commands of ``cdrm-cosim``: each module has NAME, HELP, add_arguments(parser), run(args)."""

from cdrm_cosim.commands import bench, inverse_dynamics

COMMANDS = [inverse_dynamics, bench]
