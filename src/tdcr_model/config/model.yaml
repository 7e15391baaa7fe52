# Parameters of the model node (tdcr_model model_node): the paper's 2-disk prototype
# (Table I). SI units. Applies to the node whatever its name or namespace.
/**:
  ros__parameters:
    design:
      length_m: 0.4                # L (m)
      num_disks: 2                 # n (-)
      hole_distance_m: 0.013       # r_d (m)
      youngs_modulus_pa: 169.52e9  # E (Pa)
      second_moment_m4: 5.27e-13   # I (m^4)
      friction_coefficient: 0.19   # mu (-)
    prediction:
      max_rate_hz: 20.0            # highest rate of predicted_shape/_tip, stability_margin (Hz)
      samples_per_segment: 20      # backbone samples per subsegment (-)
      evaluate_stability: true     # stability criterion for each prediction (~2 ms)
    friction: pulling              # pulling | releasing
    frame_id: tdcr_base
    diagnostics_period_s: 1.0      # (s)
