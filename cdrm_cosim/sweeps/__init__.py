"""Parameter sweeps and Monte Carlo studies on Dask distributed (``docs/sweeps.md``): sweep
files (:mod:`~cdrm_cosim.sweeps.spec`), the engine (:mod:`~cdrm_cosim.sweeps.engine`) and the
figures (:mod:`~cdrm_cosim.sweeps.figures`)."""
