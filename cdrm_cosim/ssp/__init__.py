"""SSP 1.0 (System Structure and Parameterization) packages: written from an experiment's FMU
blocks (:mod:`~cdrm_cosim.ssp.export`), read back as an experiment (:mod:`~cdrm_cosim.ssp.load`),
the XML of both in :mod:`~cdrm_cosim.ssp.ssd` (docs/ssp.md)."""
