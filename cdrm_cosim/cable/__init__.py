"""What every cable robot's controller side shares (``docs/cable_layer.md``): the model
protocol (:mod:`~cdrm_cosim.cable.protocol`), tension allocation by QP or LP
(:mod:`~cdrm_cosim.cable.allocation`) and the blocks built on the protocol alone —
``tension_allocator``, ``motor_loop``, ``inverse_dynamics``, ``tension_loop``. Importing the
package registers the blocks."""

from cdrm_cosim.cable import allocator, inverse_dynamics, motor_loop, tension_loop  # noqa: F401
