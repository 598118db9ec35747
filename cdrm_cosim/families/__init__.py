"""One package per robot family's controller side (see :mod:`cdrm_cosim.family`)."""
