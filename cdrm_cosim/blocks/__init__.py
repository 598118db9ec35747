"""Blocks: the contract (base), the Python-block registry, FMU blocks, the built-in blocks."""


def registered_block_types() -> dict:
    """Every built-in Python block type by name (importing the block packages registers them)."""
    import cdrm_cosim.blocks.cdrm  # noqa: F401
    import cdrm_cosim.blocks.generic  # noqa: F401
    from cdrm_cosim.blocks.python_block import BLOCK_TYPES

    return BLOCK_TYPES
