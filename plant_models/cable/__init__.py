"""What every cable robot's plant shares: the robot-file tables of tension bounds, drives and
elastic cables, their FMU parameters and C physics (drum, gear and motor law, elastic
unilateral cable), and the split drive FMU. Families build their plant levels on these;
equations and sign rules: ``docs/cable_layer.md``."""
