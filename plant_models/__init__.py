"""Plant physics written in Python, robot description files, and the FMU generator."""
