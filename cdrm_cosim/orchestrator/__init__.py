"""Multi-rate co-simulation of FMU blocks and Python blocks on an integer-nanosecond clock."""
