"""Blocks: the contract (base), the Python-block registry, FMU blocks, the built-in blocks."""


def registered_block_types() -> dict:
    """Every Python block type by name: the generic blocks, the shared cable-robot blocks and
    every robot family's (importing their packages registers them)."""
    import cdrm_cosim.blocks.generic  # noqa: F401
    import cdrm_cosim.cable  # noqa: F401
    from cdrm_cosim.blocks.python_block import BLOCK_TYPES
    from cdrm_cosim.family import families

    families()
    return BLOCK_TYPES
