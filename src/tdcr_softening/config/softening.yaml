# Parameters of the softening node (tdcr_softening softening_node). SI units.
/**:
  ros__parameters:
    design:                          # the robot (the paper's 2-disk prototype, Table I)
      length_m: 0.4
      num_disks: 2
      hole_distance_m: 0.013
      youngs_modulus_pa: 169.52e9
      second_moment_m4: 5.27e-13
      friction_coefficient: 0.19
    # limits.critical_margin, allow_beyond_critical: shared with the tension controller, in
    # stability_limit.yaml (node defaults 0.95, false; followed live from the controller)
    controller_node: tension_controller   # whose limit is followed; "" = standalone
    stiffness_mode: fixed-tensions   # fixed-tensions | held-angle
    ramp_rate_n_per_s: 5.0           # per-tendon setpoint rate limit (N/s)
    publish_rate_hz: 20.0
    friction: pulling
