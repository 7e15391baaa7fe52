# Parameters of the tension controller (tdcr_driver tension_controller). SI units.
# Ranges are declared in the node; gains, limits and the rate can be changed live.
/**:
  ros__parameters:
    design:                        # the robot (Table I); T_BP = EI pi^2 / (L/n)^2, eq. (13)
      length_m: 0.4                # L (m)
      num_disks: 2                 # n (-)
      hole_distance_m: 0.013       # r_d (m)
      youngs_modulus_pa: 169.52e9  # E (Pa)
      second_moment_m4: 5.27e-13   # I (m^4)
      friction_coefficient: 0.19   # mu (-)
    control_rate_hz: 20.0          # (Hz); 100-200 Hz work too
    loop_trigger: measurement      # measurement: update on the reading that completes a
                                   # period (timer as fallback); timer: on the timer only
    gains:
      kp: 0.02                     # (duty/N); 0.01 left a slow ~3 s oscillation when a tendon
                                   # is nearly slack (coupled tendon paths)
      ki: 0.08                     # (duty/(N s))
      feed_forward: 0.016666666666666666   # (duty/N) = 0.9 / stall tension at full duty (54 N)
      setpoint_weight: 1.0         # b of the P term (-): 1 = plain PI
      # differential mode T1 - T2 (the robot bending, ~30x more compliant than the common
      # mode): higher gains settle a 2 -> 15 N step of one tendon in ~1.4 s (0.02/0.08: > 6 s);
      # the setpoint weight keeps its overshoot at ~1 % over 0-30 ms of loop latency
      kp_differential: 0.2         # (duty/N)
      ki_differential: 0.8         # (duty/(N s))
      setpoint_weight_differential: 0.7   # (-)
    limits:
      duty_min: -0.5               # (-)
      duty_max: 1.0                # (-)
      duty_rate_per_s: 2.0         # (1/s)
      hard_limit_n: 45.0           # largest setpoint per tendon (N)
      # critical_margin and allow_beyond_critical: shared with the softening node, in
      # tdcr_softening/config/stability_limit.yaml (node defaults: 0.95, false)
    stale_timeout_min_s: 0.1       # stale after max(3 periods, this) (s)
    start_enabled: true
    startup:
      pretension_n: 1.0            # (N)
      timeout_s: 10.0              # (s)
    wiring_check:
      duty_rate_per_s: 0.1         # (1/s)
      max_duty: 0.3                # (-)
      rise_n: 0.5                  # (N)
      margin_n: 0.25               # more than the other tendon's rise (N)
    diagnostics_period_s: 1.0      # (s)
