"""What a scene resolves to before any engine sees it: the active effects and the time-step
guard (:mod:`~drumgen.model.effects`), the initial configuration
(:mod:`~drumgen.model.packing`), clump tables (:mod:`~drumgen.model.clumps`), the rough wall
(:mod:`~drumgen.model.rough_wall`) and the dump columns (:mod:`~drumgen.model.outputs`)."""
