"""The command-line tools of the stack's graph: ``tdcr_rig`` (:mod:`.rig`), ``tdcr_experiment``
(:mod:`.experiment`), ``tdcr`` (:mod:`.tdcr`), ``tdcr_analyze`` (:mod:`.analyze`), and running
the graph they share (:mod:`.graph`)."""
