"""Drawing and reporting a run's results: a run directory read back (:mod:`.run_dir`), its
figures (:mod:`.figures`), the markdown report comparing loops (:mod:`.report`) and the robot's
animation (:mod:`.animation`)."""
