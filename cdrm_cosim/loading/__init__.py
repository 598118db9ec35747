"""Loading an experiment: the experiment file read, checked and built into simulations
(:mod:`.experiment`), its robot plants as FMU blocks (:mod:`.plant_groups`), the unit of every
recorded column (:mod:`.signal_units`), the note a slow first load shows (:mod:`.start_note`),
and CASPR models read as robot files (:mod:`.caspr_import`)."""
