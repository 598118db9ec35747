"""Built-in generic blocks; importing this package registers them in ``BLOCK_TYPES``:

- sources (no inputs; outputs q, qd, qdd): ``quintic``, ``exponential``, ``sinusoid``, ``circle``
- control: ``pid``, ``transfer_function``, ``unit_delay``, ``saturation``
- measurement: ``quantizer``, ``noise``, ``latency``, ``sample_hold``, ``sensor``

Parameters: element-wise lists of 1 entry (broadcast) or n entries; cross-field errors are
:class:`ParameterError` (a ValueError with ``key`` and ``reason``), turned into a one-line
:class:`~cdrm_cosim.config.ConfigError` by :func:`parameters_from_table`.
"""

from cdrm_cosim.blocks.generic import delay, measurement, pid, saturation, sources, transfer_function
from cdrm_cosim.blocks.generic._common import ParameterError, parameters_from_table

__all__ = [
    "ParameterError",
    "parameters_from_table",
    "delay",
    "measurement",
    "pid",
    "saturation",
    "sources",
    "transfer_function",
]
