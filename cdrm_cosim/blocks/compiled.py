"""Compiled steps: what a block offers the compiled tick loop
(:mod:`cdrm_cosim.orchestrator.compiled`) so that stretches of ticks run without Python.

A block whose step is one numba kernel returns a :class:`CompiledStep` from
``compiled_step()``: the kernel and its arguments, with :data:`T` and :data:`DT` standing for
the step's t and dt. Arrays (C-contiguous float64 or int64) are passed as views of the same
memory (the block keeps them for the run), Python numbers as constants of the compiled loop,
:class:`Address` values as machine addresses (e.g. an FMU's C entry points) and a numpy
random ``Generator`` as a generator built in the loop from its bit generator's addresses
(:func:`generator_at`: numba draws from that bit generator as numpy does, bit for bit). The block's own ``step`` calls the same
kernel with the same arguments, so both loops compute the same numbers. A kernel with
``status`` returns 0, or a nonzero status after which the loop stops and hands it to
``failed(status, t, dt)``, which raises what the block's ``step`` would have raised. A block
whose step is several kernels called in turn returns a tuple of them (they pass values
through arrays the block keeps, e.g. a status array one writes and the next reads).

The FMI calls: :func:`fmi_values_call` (fmi2SetReal / fmi2GetReal and every call of that
shape) and :func:`fmi_do_step_call` call a C function pointer given as an address, from
numba code, with the argument types of the FMI 2.0 prototypes; :func:`python_step` calls a
ctypes callback ``int(double t, double dt)``, the way the compiled loop runs a step that has no
kernel.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Callable

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

#: stand for the step's time t and step dt among a kernel's arguments
T, DT = "t", "dt"


@dataclass(frozen=True)
class Address:
    """A machine address passed to a kernel as an integer (intp)."""

    value: int


@dataclass(frozen=True, eq=False)
class CompiledStep:
    """A block's step as one numba kernel call (see the module docstring)."""

    kernel: Callable
    args: tuple
    status: bool = False  #: the kernel returns a status (0: success)
    failed: Callable[[int, float, float], None] | None = None  #: raises for a nonzero status


@intrinsic
def fmi_values_call(typingctx, function, component, references, size, values):
    """``function(component, references, size, values)`` -> int32: a C function pointer of the
    shape of fmi2SetReal / fmi2GetReal, every argument an address or a count (intp)."""
    signature = types.int32(types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, sig, args):
        word = ir.IntType(64)
        prototype = ir.FunctionType(ir.IntType(32), [word, word, word, word])
        return builder.call(builder.inttoptr(args[0], prototype.as_pointer()), args[1:])

    return signature, codegen


@intrinsic
def fmi_do_step_call(typingctx, function, component, t, dt, no_prior_state):
    """``function(component, t, dt, no_prior_state)`` -> int32: fmi2DoStep through its address."""
    signature = types.int32(types.intp, types.intp, types.float64, types.float64, types.int32)

    def codegen(context, builder, sig, args):
        prototype = ir.FunctionType(ir.IntType(32), [ir.IntType(64), ir.DoubleType(), ir.DoubleType(), ir.IntType(32)])
        return builder.call(builder.inttoptr(args[0], prototype.as_pointer()), args[1:])

    return signature, codegen


@intrinsic
def python_step_call(typingctx, function, t, dt):
    """``function(t, dt)`` -> int32 through its address: a ctypes callback running a Python step."""
    signature = types.int32(types.intp, types.float64, types.float64)

    def codegen(context, builder, sig, args):
        prototype = ir.FunctionType(ir.IntType(32), [ir.DoubleType(), ir.DoubleType()])
        return builder.call(builder.inttoptr(args[0], prototype.as_pointer()), args[1:])

    return signature, codegen


@njit(cache=True)
def python_step(function, t, dt):
    """The compiled loop's call of a step that has no kernel: its ctypes callback at the address
    ``function`` (0, or 1 after the step raised)."""
    return python_step_call(function, t, dt)


@intrinsic
def generator_at(typingctx, state_address, state, next_uint64, next_uint32, next_double, bit_generator):
    """A numpy ``Generator`` value from the addresses of its bit generator's ctypes interface
    (:func:`generator_addresses`), built as numba's unboxing builds it, without a Python object
    (its owner keeps the generator alive): the compiled loop draws from the block's own
    generator, bit for bit, without the ~25 µs of unboxing one at every call."""
    generator = types.NumPyRandomGeneratorType("NumPyRandomGeneratorType")
    bit_type = types.NumPyRandomBitGeneratorType("bit_generator")

    def codegen(context, builder, sig, args):
        bits = cgutils.create_struct_proxy(bit_type)(context, builder)
        bits.parent = cgutils.get_null_value(bits.parent.type)
        (bits.state_address, bits.state, bits.fnptr_next_uint64, bits.fnptr_next_uint32, bits.fnptr_next_double,
         bits.bit_generator) = args
        value = cgutils.create_struct_proxy(generator)(context, builder)
        value.bit_generator = bits._getvalue()
        value.meminfo = cgutils.get_null_value(value.meminfo.type)
        value.parent = cgutils.get_null_value(value.parent.type)
        return value._getvalue()

    return generator(types.intp, types.intp, types.intp, types.intp, types.intp, types.intp), codegen


def generator_addresses(generator) -> tuple[int, ...]:
    """The addresses :func:`generator_at` takes, from ``generator.bit_generator.ctypes`` (as
    numba reads them when it unboxes a Generator)."""
    interface = generator.bit_generator.ctypes
    pointer = lambda function: ctypes.cast(function, ctypes.c_void_p).value  # noqa: E731
    return (int(interface.state_address), int(interface.state.value), pointer(interface.next_uint64),
            pointer(interface.next_uint32), pointer(interface.next_double), int(interface.bit_generator.value))


@intrinsic
def float64_pointer(typingctx, address):
    """The address (intp) as a float64 pointer (for ``numba.carray``)."""
    signature = types.CPointer(types.float64)(types.intp)

    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return signature, codegen


@intrinsic
def int64_pointer(typingctx, address):
    """The address (intp) as an int64 pointer (for ``numba.carray``)."""
    signature = types.CPointer(types.int64)(types.intp)

    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int64)))

    return signature, codegen
