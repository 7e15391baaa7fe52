"""Experiments on the rig, offline and pure (no rclpy): the stiffness experiment's protocol
(:mod:`.protocol`), reading a bag (:mod:`.data`), its load segments and trials
(:mod:`.segments`), the stiffness and the model's prediction (:mod:`.stiffness`), tension
tracking (:mod:`.tracking`) and figures (:mod:`.plots`)."""
