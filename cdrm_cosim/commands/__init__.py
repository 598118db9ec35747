"""Sub-commands of ``cdrm-cosim``: each module has NAME, HELP, add_arguments(parser), run(args)."""

from cdrm_cosim.commands import bench, export_fmus, inverse_dynamics, list_, plot, run, validate

COMMANDS = [run, validate, list_, plot, inverse_dynamics, bench, export_fmus]
