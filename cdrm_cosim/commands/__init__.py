"""Sub-commands of ``cdrm-cosim``: each module has NAME, HELP, add_arguments(parser), run(args)."""

from cdrm_cosim.commands import bench, inverse_dynamics, list_, plot, run, validate

COMMANDS = [run, validate, list_, plot, inverse_dynamics, bench]
