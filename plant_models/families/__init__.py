"""One package per robot family's plant side (see :mod:`plant_models.family`)."""
