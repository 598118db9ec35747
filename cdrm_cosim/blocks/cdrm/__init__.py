"""CDRM control blocks (seed 000, MODELS.md §1 Control); importing this package registers them.

Each module below adds its block types to the registry on import.
"""

from cdrm_cosim.blocks.cdrm import allocator  # noqa: F401
from cdrm_cosim.blocks.cdrm import motor_loop  # noqa: F401
from cdrm_cosim.blocks.cdrm import adaptive  # noqa: F401
from cdrm_cosim.blocks.cdrm import feedforward  # noqa: F401
