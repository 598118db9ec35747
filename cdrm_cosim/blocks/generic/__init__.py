"""Built-in generic blocks; importing this package registers them in ``BLOCK_TYPES``:

- sources (no inputs; outputs q, qd, qdd): ``quintic``, ``exponential``, ``sinusoid``, ``circle``
- control: ``pid``, ``transfer_function``, ``unit_delay``, ``saturation``, ``linear``
- measurement: ``quantizer``, ``noise``, ``latency``, ``sample_hold``, ``sensor``

Parameters: element-wise lists of 1 entry (broadcast) or n entries; cross-field errors are
:class:`~plant_models.datafiles.ParameterError`, turned into a one-line ConfigError by
:func:`~plant_models.datafiles.from_table`.
"""

from cdrm_cosim.blocks.generic import delay, linear, measurement, pid, saturation, sources, transfer_function

__all__ = [
    "delay",
    "linear",
    "measurement",
    "pid",
    "saturation",
    "sources",
    "transfer_function",
]
