# Parameters of the simulator node (tdcr_driver simulator_node): the rig and the paper's 2-disk
# prototype (Table I). SI units. Applies to the node whatever its name or namespace.
/**:
  ros__parameters:
    design:
      length_m: 0.4                # L (m)
      num_disks: 2                 # n (-)
      hole_distance_m: 0.013       # r_d (m)
      youngs_modulus_pa: 169.52e9  # E (Pa)
      second_moment_m4: 5.27e-13   # I (m^4)
      friction_coefficient: 0.19   # mu (-)
    friction: pulling              # pulling | releasing
    time_scale: 1.0                # simulated s per wall s (-)
    publish_clock: false           # /clock with the simulated time (use_sim_time elsewhere)
    rates:
      tensions_hz: 100.0           # tendon_tensions and integration step (Hz, simulated)
      shape_hz: 20.0               # measured_shape / measured_tip (Hz, simulated)
    seed: 0                        # sensor noise seed (-)
    sensor:
      noise_n: 0.05                # force reading noise, standard deviation (N)
      cutoff_hz: 20.0              # amplifier low-pass (Hz)
    pulley_radius_m: 0.01          # (m)
    tendon_stiffness_n_per_m: 20000.0   # (N/m)
    command_timeout_s: 0.15        # release without commands (s, simulated)
    hard_limit_n: 45.0             # release above this tension (N)
    weight:
      mass_g: 5.0                  # mass hung by ~/hang_weight (g): 2, 5, 7, 10, 12, 15
      direction_rad: -1.5707963267948966   # pull direction in tdcr_base (rad): -y0
    frame_id: tdcr_base
    diagnostics_period_s: 1.0      # (s)
