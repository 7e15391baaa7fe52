"""Every tolerance of the tests, named by its reason (house rule 4: no number without one).

A tolerance here says how close a computed value must come to its reference, or how far a
measured one may go (error bounds, acceptance bounds). Inputs of a computation (tensions,
lengths, steps), timeouts and sample counts stay in the tests. Two equal values with
different reasons have two names; a name is used only where its reason holds. Units: SI
unless the name says otherwise (``_N``, ``_M``, ``_S``, ``_MS``, ``_NS``, ``_HZ``, ``_PCT``);
``_REL`` is relative, ``_ABS`` absolute in the unit of the compared value.
"""

from __future__ import annotations

import numpy as np

# ============================================================================ floating point
#: An rtol of zero: the bound is the absolute one alone (assert_allclose's default rtol is 1e-7).
ABSOLUTE_ONLY = 0.0
#: Bit for bit: float32 values written to a bag and read back unchanged.
EXACT = 0
#: A few ulp of values of order 1 computed by exact formulas (cos(pi/2) = 6e-17, quaternions).
ULP_ABS = 1e-15
#: A few ulp, relative: the same number through a different exact formula (sqrt, atan2, a sum).
ULP_REL = 1e-15
#: An angle near 2 pi + 0.5 (ulp 9e-16) wrapped back to 0.5: its round-off, a few ulp more.
WRAPPED_ANGLE_ABS = 1e-14
#: A parameter file's decimal and the node's default: the same literal parsed twice.
YAML_ROUND_TRIP_REL = 1e-15
#: Round-off of a short computation on values of order 1-100 (a sum, a mean, a recomputation).
ROUND_OFF_ABS = 1e-12
#: The same formula evaluated twice in floating point (here and in the code, or in two runs).
ROUND_OFF_REL = 1e-12
#: Tensions a node or the planner made equal to a target or a bound: round-off (~1e-14 N)
#: within statics.TENSION_TOL = 1e-9, the resolution below which the core counts zero.
TENSION_ROUND_OFF_N = 1e-9
#: A rate-limited step compared with rate * dt: the planner's own product, up to round-off.
RATE_ROUND_OFF_REL = 1e-9
#: A clock summed from fixed steps (or a stamp at an event's time): ulps off the exact instant.
CLOCK_ROUND_OFF_S = 1e-9
#: Samples picked by the value they were written with (a force level, 1e-3 N or more apart).
SAME_FLOAT_ABS = 1e-9
#: A ROS stamp has whole nanoseconds: seconds -> (sec, nanosec) -> seconds rounds to 1 ns.
STAMP_RESOLUTION_S = 1e-9
#: Curvature (1/m) recomputed from internal forces of ~10 N over EI = 0.09 N m^2: round-off
#: of the positions (1e-12) amplified by those factors.
CURVATURE_ROUND_OFF_ABS = 1e-9

# ================================================================= solvers and integration
# ---- the statics core (statics.RESIDUAL_TOL = 1e-10 N times the load scale max(1 N, T))
#: Converged solves: residual <= 1e-10 x loads of 1-25 N leaves ~1e-9 in tensions (N), tips
#: and path lengths (m, rad), states, and in what symmetry or a constraint makes exact.
NEWTON_ABS = 1e-9
#: A converged solve's reported residual: 1e-10 x max(1 N, T) is below 1e-8 for T < 100 N.
CONVERGED_RESIDUAL_MAX = 1e-8
#: theta(L) = theta_d is a row of the inverse residual: met to RESIDUAL_TOL = 1e-10 itself.
INVERSE_ANGLE_ABS = 1e-10
#: Mirror images (t1, t2) and (t2, t1) are separate solves, each to RESIDUAL_TOL (1e-10).
MIRROR_ABS = 1e-10
#: ... and quantities derived from them (tip angles, stiffnesses), relative.
MIRROR_REL = 1e-9
#: One equilibrium reached by two solves (cold and warm start, forward of an inverse, a
#: discovered or continued one and a fresh one): each to RESIDUAL_TOL, together ~1e-8.
TWO_SOLVES_ABS = 1e-8
#: The batch Newton and forward_statics from one guess, same settings: the same iterates
#: up to round-off, both stopped at RESIDUAL_TOL.
BATCH_VS_SINGLE_ABS = 1e-9
#: Zero by symmetry in a discovered or continued configuration (S-shape tip angle, a straight
#: subsegment's angle): solver error, while bent shapes differ by 1e-2 or more.
SHAPE_ZERO_ABS = 1e-8
#: A constraint row of a re-planned inverse solve (t1 + t2 = T_d), as a relative bound.
CONSTRAINT_REL = 1e-6
#: The inverse Jacobian is well conditioned: far from 1/eps = 4.5e15, where Newton fails.
INVERSE_JACOBIAN_MAX_COND = 1e12
#: statics.TIME_LIMIT_S: a solve, converging or not, returns within its time limit.
SOLVE_TIME_LIMIT_S = 1.0
#: A chord through zero found by a 0.02 N sweep: the shortest sampled chord is below 1 mm.
COLLISION_CHORD_M = 1e-3
#: The backbone resampled by a second integration against the solve's tip (m, rad).
RESAMPLED_BACKBONE_ABS = 1e-9
#: p' = y_b(theta) by the midpoint rule on 1 cm samples: ~1.3e-4; a wrong axis is off 1e-2.
MIDPOINT_RULE_ABS = 1e-3

# ---- the nodes (the model node warm-starts from its previous solve: two solves, see above)
#: The model node's tip (m, rad) and tensions (N) against a cold solve here.
NODE_VS_CORE_ABS = 1e-9
#: ... its shooting state (forces up to 25 N, curvatures), which the solve fixes less tightly.
NODE_VS_CORE_STATE_ABS = 1e-7
#: ... its stiffness and compliance, relative.
NODE_VS_CORE_REL = 1e-9
#: K along pi/2 is 1/c_yy up to terms in cos(pi/2) = 6e-17: the node's K_d against its K_yy.
DIRECTIONAL_STIFFNESS_REL = 1e-9
#: One linearisation computed twice (the analysis from the bag's setpoints, and here).
SAME_LINEARISATION_REL = 1e-9

# ---- bench/baseline.py (RK45 at rtol 1e-10, scipy root, CONVERGED_RESIDUAL = 1e-9)
#: A baseline solve accepted at residual 1e-9 (N): its states, tips and tensions to 1e-9.
BASELINE_RESIDUAL_ABS = 1e-9
#: The model's tip (m, rad) against the baseline's: RK45's error at rtol 1e-10.
BASELINE_TIP_ABS = 1e-8
#: ... the shooting states (forces in N, curvatures in 1/m), larger numbers.
BASELINE_STATE_ABS = 1e-6
#: ... the inverse tensions (N).
BASELINE_TENSION_ABS = 1e-7
#: A solver's tip against the closed-form cantilever elastica (m and rad): RK45 at rtol
#: 1e-10 (baseline) or the model's flow and Newton, far above the elastica's own 1e-9.
CANTILEVER_AGREEMENT = 1e-7
#: The baseline's finite-difference determinant (central differences, RK45) vs the exact one.
DETERMINANT_RTOL = 1e-4
#: K from a 1e-6 N probe force (the paper's, Sec. V.A) vs the exact linearisation: the
#: solves' error (~1e-12 m) over the tiny displacement.
STIFFNESS_RTOL = 1e-4
#: ... the absolute part of that comparison, on compliances (m/N) that may vanish.
PROBE_COMPLIANCE_ABS = 1e-6

# ---- the closed-form elastica (support/elastica.py) against a tight shooting
#: Agreement required between the closed form and the shooting, relative to L (rad for theta).
AGREEMENT = 1e-9
#: Tolerances of the shooting reference (solve_ivp DOP853); far tighter than AGREEMENT.
IVP_RTOL = 1e-12
IVP_ATOL = 1e-14
#: brentq's tolerances on the base curvature of the shooting (rtol: the least it accepts).
SHOOT_XTOL = 1e-15
SHOOT_RTOL = 4.0 * np.finfo(float).eps
#: At P L^2 / EI = 1e-3 the elastica departs from linear beam theory by O(1e-6) relative.
LINEAR_BEAM_REL = 1e-5
#: ... and y_L from L by the shortening O((P L^2 / EI)^2) ~ 1e-7.
LINEAR_BEAM_ABS = 1e-6

# ---- the subsegment integrator (rod.py: 8th-order tableau, STEP_RATE 0.25 -> ~1e-13)
#: The reference solve_ivp DOP853 run, tighter than the flow it checks.
ROD_REFERENCE_IVP_RTOL = 1e-13
ROD_REFERENCE_IVP_ATOL = 1e-14
#: The flow map against that reference (states of order 1-100).
ROD_FLOW_ABS = 1e-11
#: A force-free arc: theta is linear in s, integrated exactly up to round-off ...
ARC_ANGLE_ABS = 1e-14
#: ... the position by the 8th-order tableau at its step size.
ARC_POSITION_ABS = 1e-13
#: The linearised straight cantilever at T = 0 against 3 EI / L^3 (variational flow, exact).
LINEAR_CANTILEVER_REL = 1e-9

# ---- finite differences (central, step h: error O(h^2) + round-off eps |r| / h)
#: Relative part of every central-difference check.
FD_REL = 1e-6
#: Jacobian columns, h = 1e-6 on residual rows of up to ~100 (round-off ~1e-8).
FD_JACOBIAN_ABS = 1e-7
#: Parameter derivatives (tension, friction, the flow's inputs), h = 1e-5 or more.
FD_PARAMETER_ABS = 1e-8
#: The tip-force derivative of a continuation residual, h = 1e-6 on rows of a few N.
FD_TIP_FORCE_ABS = 1e-9
#: One-sided differences with a 1e-3 N step (first order): relative ...
FD_FORWARD_REL = 0.05
#: ... and absolute (m/N) parts.
FD_FORWARD_ABS = 1e-7

# ---- stability, critical forces, continuation
#: The numeric T_BP (minimize_scalar on a singular value) against EI pi^2 / ell^2.
CRITICAL_SEARCH_REL = 1e-6
#: Singular at T_BP: sigma_min / sigma_max below this there (it is ~0.1 at 0.9 T_BP).
SINGULAR_RATIO = 1e-7
#: The continuation's branch point (bisection to bp_tol) against critical_tension's (N).
BRANCH_POINT_ABS_N = 1e-6
#: The continuation's limit point against the fold's extended system solved with scipy.
LIMIT_POINT_ABS = 1e-8
#: scipy root's xtol on that extended system: tighter than LIMIT_POINT_ABS.
FOLD_ROOT_XTOL = 1e-14
#: The continuation's end where T2 = 0 (located by bisection): T2 (N) ...
CONTINUATION_END_T2_ABS = 1e-7
#: ... and its parameter against minimum_total_tension's solve (N).
CONTINUATION_END_LAM_ABS = 1e-6
#: Continuation points (corrected to the continuation's tolerance) against fresh solves.
CONTINUATION_POINT_ABS = 1e-7
#: Classifies the one-subsegment shapes at 25 N by their tip angle (|theta(L)| ~ 1.98 rad).
ONE_SUBSEGMENT_THETA_ABS = 0.05
#: The last stability node sits 1/20 subsegment before the tip, where D -> 1/EI.
DETERMINANT_NEAR_TIP_REL = 0.2
#: c_01 = c_10 for a conservative load (a Hessian's inverse) at a solve's accuracy.
SYMMETRIC_COMPLIANCE_REL = 1e-8

# ========================================================================= the paper's values
#: A value the paper prints to 3-4 significant digits (T_BP = 22.04 N, F_e = 5.51 N).
PAPER_DIGITS_REL = 1e-3
#: T_BP = EI pi^2 / ell^2 = 22.0431 N (eq. (13)) written to 3 decimals as 22.043 (N).
T_BP_DECIMALS_ABS_N = 1e-3
#: ... and relative, where 0.95 x 22.043 N stands for the default limit.
T_BP_DECIMALS_REL = 1e-4
#: Values read off the paper's figures or given to ~2 digits (K = 9.41, 5.74, 13.10 N/m,
#: T_d,min = 8.6 N; the model gives 8.88 N).
PAPER_FIGURE_REL = 0.05
#: The limit point T_LP = 29.3 N, read off Fig. 3 (a fold, located on a coarse diagram).
PAPER_LIMIT_POINT_REL = 0.03
#: T_BP under a 2 N axial tip force, 15.43 N in the text on Fig. 7a (the model: 15.44 N).
PAPER_TIP_FORCE_T_BP_REL = 0.01
#: The end of Branch 1 (hole collision), given as 46 N in Sec. III.A.
PAPER_HOLE_COLLISION_ABS_N = 1.0
#: Bisshopp & Drucker (1945) tabulate x/L and y/L to 5 decimals ...
PUBLISHED_TABLE_ABS = 1e-5
#: ... and the tip angle to 0.01 degree.
PUBLISHED_TABLE_DEG_ABS = 1e-2

# ========================================== planning, shapes, fits and experiments (synthetic)
#: A total tension the planner set to margin x T_BP: equal up to its 1e-9 guards.
LIMIT_REL = 1e-9
#: The planner's K at its tensions vs the commanded K (brentq to 1e-4 on the K(T_d) curve).
PLANNED_STIFFNESS_REL = 1e-3
#: A planned total tension (an inverse solve's t1 + t2, through a ramp and DDS) vs the target.
PLANNED_TOTAL_ABS_N = 1e-6
#: Setpoints along a ramp between two plans: equilibria near theta_d (rad), not exactly on it.
RAMP_ANGLE_ABS = 2e-2
#: The softening node's K at its setpoints, from its plan, against the core's solve there.
NODE_STIFFNESS_REL = 2e-2
#: The node's state K_xx, K_yy (of its plan on the 0.25 N K(T_d) grid) against the core's.
NODE_AXIS_STIFFNESS_REL = 1e-2
#: The rig's printed K_pred at the chosen T_d against the commanded K (3 decimals, the plan).
RIG_PREDICTED_K_REL = 0.02
#: A least-squares line through exact data: the normal equations' round-off (relative).
EXACT_FIT_REL = 1e-9
#: ... whose 95 % confidence interval collapses onto the slope (residuals are round-off).
EXACT_FIT_CONFIDENCE_REL = 1e-6
#: 200 noisy fits with a 95 % interval: the coverage's binomial scatter is 1.5 % (-3 sigma) ...
COVERAGE_MIN = 0.9
#: ... (+2.6 sigma).
COVERAGE_MAX = 0.99
#: K fitted to 3 trials x 6 weights with 0.1 mm noise on the displacements.
NOISY_FIT_REL = 0.03
#: The mean of 3 trials with 0.1 mm noise at one weight against |F| / K (m).
MEAN_DISPLACEMENT_ABS_M = 1e-4
#: A displacement the bag was written from without noise: the synthetic tip's exponential
#: approach (tau 40 ms) has settled far below this when the window opens (m).
SETTLED_TAIL_M = 1e-9
#: K fitted to displacements that are statics solves (1e-12 m each over 2-20 mm), relative.
NONLINEAR_K_REL = 1e-6
#: ... the analysis's error against its own prediction, in percent.
NONLINEAR_K_ERROR_PCT = 1e-4
#: The linearised K against a finite difference with a 1e-5 N force (solves' error / 1e-6 m).
SMALL_FORCE_FD_REL = 2e-3
#: A line fitted to 1e-4 - 3e-4 N forces against the slope at zero force (the curvature).
SMALL_FORCE_LINE_REL = 5e-3
#: The analysis prints K with 4 significant digits (%.4g): rounding <= 5e-4.
PRINTED_4G_REL = 1e-3
#: The rig prints theta_d with 4 decimals (%.4f): rounding <= 5e-5 rad.
PRINTED_4F_ABS = 1e-4
#: Tracking over a bag with 0.02 N tension noise: the mean error (N) ...
TRACKING_MEAN_ERROR_N = 0.01
#: ... and the largest one (5 sigma).
TRACKING_MAX_ERROR_N = 0.1
#: float32 keeps 24 bits: decoded float32 points, relative ...
FLOAT32_REL = 1e-6
#: ... and absolute on coordinates of ~0.1 m (ulp 7e-9), float64 fields too.
POINT_DECODE_ABS = 1e-7
#: Backbone nodes from a cloud with 0.1 mm noise: within 3 sigma of the generating curve (m).
EXTRACTION_NODE_M = 3e-4
#: The tip found in a cloud that thins out towards it (density ~ s^(-0.4)) (m).
EXTRACTION_TIP_M = 3e-3
#: The tip found in a uniform cloud of 6000 points with 0.1 mm noise (m).
CLOUD_TIP_M = 5e-4
#: E, r_d or mu recovered from synthetic shapes with 0.3 mm noise per coordinate.
CALIBRATION_REL = 0.02
#: The calibrated shape error at the 0.3 mm noise level (m).
CALIBRATED_SHAPE_M = 1e-3

# ============================================================ the rig plant, fakes, simulator
#: The simulator's and the rig amplifier's force noise (N, standard deviation).
SENSOR_NOISE_N = 0.05
#: Its sample standard deviation over 400 filtered readings: ~4 % scatter, the filter's shape.
NOISE_STD_REL = 0.2
#: The same from 50 readings of the simulator node over DDS (N): lower ...
NOISE_STD_MIN_N = 0.02
#: ... and upper bound around 0.05 N.
NOISE_STD_MAX_N = 0.1
#: The mean of 10-50 readings with 0.05 N noise (and 1/18 N ADC steps on the Arduino path).
NOISY_MEAN_N = 0.1
#: One reading through the fake ADC: 0.05 N noise and 1/18 N steps.
ADC_SINGLE_READING_N = 0.2
#: The mean of 2 s of readings through the fake ADC (10-bit steps, noise, calibration).
ADC_QUANTISED_MEAN_N = 0.15
#: The emulated ADC's 102 counts minus the 102-count offset: zero up to float conversion.
ADC_ZERO_N = 1e-6
#: Below one count (1/18 N = 0.056 N): the emulated ADC reads exactly the expected count.
ADC_COUNT_EXACT_N = 0.01
#: The stall tension after 4 s at equal duties: what is left of the transient.
STALL_SETTLED_REL = 2e-3
#: At rest (rad/s): the motors' speed after settling.
AT_REST_SPEED_RAD_S = 1e-3
#: The stall tension after 8 s with the robot bent: its soft differential mode still creeps.
STALL_BENT_REL = 1e-2
#: A self-locking gear holds a forced tension: only the integrator's round-off moves it (N).
SELF_LOCK_HOLD_N = 1e-9
#: ... and a self-locking gear still pulls to its stall tension.
SELF_LOCK_STALL_REL = 1e-3
#: The plant's configuration (refreshed periodically) lags the current tension (N).
PATH_REFRESH_LAG_N = 0.5
#: A small bend is not exactly an arc: path shortening ~ r_d |theta(L)| per unit tension.
SMALL_BEND_REL = 0.05
#: A 15 g weight changes the held tensions by far more than this (N).
WEIGHT_EFFECT_N = 1e-4
#: The device clock's allowed drift (1e-4 x 30 ms = 3 us at a burst) with margin (ns).
DEVICE_DRIFT_NS = 5_000
#: A first-order plant after 5 s (many loop time constants) at the setpoint (N).
FIRST_ORDER_SETTLED_N = 1e-3

# ---- the acceptance bounds of the tension loop
#: Settled: the 0.5 s moving mean within +-0.1 N of the setpoint for good (N).
SETTLE_BAND_N = 0.1
#: ... within 2 s of the step (s).
SETTLE_S = 2.0
#: Overshoot of the 0.1 s mean, in % of the step.
STEP_OVERSHOOT_PCT = 5.0
#: ... the same bound as a factor on a step from zero.
STEP_OVERSHOOT_FACTOR = 1.05
#: The fake's plant runs through the real driver, a pty and two more processes on a shared
#: machine: its overshoot of the 0.1 s mean varies (1-7 % measured, settling in 0.8-1.2 s).
FAKE_OVERSHOOT_PCT = 10.0
#: Standard deviation of the raw samples after settling (N).
STEADY_STD_N = 0.1
#: The true (unfiltered) plant tension against the 10 N setpoint the loop holds (N).
TRUE_TENSION_ABS_N = 0.3
#: The pretension of the wiring check held at the motors (1 N setpoint) (N).
PRETENSION_ABS_N = 0.3
#: The measured K against the nonlinear model (issue 8), in %.
K_TOLERANCE_PCT = 5.0
#: The rig's tip angle against theta_d, averaged over 2 s (simulated, friction off), degrees.
RIG_TIP_ANGLE_DEG = 1.0

# ================================================================================== timing
#: Added to the issue's timing bounds in process tests (a shared, noisy VM) (s).
SLACK_S = 0.25
#: The fake Arduino's thread on a loaded 2-core machine (s).
FAKE_THREAD_SLACK_S = 0.1
#: The controller's timer and DDS on a loaded machine, after its own periods (s).
CONTROLLER_JITTER_S = 0.1
#: The firmware watchdog releases 200 ms +- 50 ms after the last valid command (s) ...
WATCHDOG_JITTER_S = 0.05
#: ... at the latest (s) ...
WATCHDOG_LATEST_S = 0.25
#: ... in milliseconds, on the emulated MCU: earliest ...
WATCHDOG_EARLIEST_MS = 150.0
#: ... latest.
WATCHDOG_LATEST_MS = 250.0
#: The driver's command timeout (150 ms) is measured from the host's send: not before 100 ms.
COMMAND_TIMEOUT_EARLIEST_S = 0.1
#: An unplugged device is an ERROR on /diagnostics within 200 ms (the issue) (s).
UNPLUG_ERROR_S = 0.2
#: The driver streams again within 5 s of a port reset (its reconnect backoff) (s).
DRIVER_RECOVERY_S = 5.0
#: The harness's reset and the pty's open are stamped by different threads (s).
RESET_TIMING_SLACK_S = 0.05
#: A link read that waits for its 0.05 s timeout, less the clock's granularity (s).
READ_TIMEOUT_MIN_S = 0.04
#: A handshake that waits for the fake's 0.1 s reset delay, less the granularity (s).
RESET_DELAY_MIN_S = 0.09
#: A handshake that waits for the fake's 0.2 s answer delay, less a thread's start (s).
DELAYED_ANSWER_MIN_S = 0.15
#: A silent PMX read gives up after its 0.3 s timeout, well within this (s).
PMX_TIMEOUT_RETURN_S = 2.0
#: The model node answers a new measurement within one period (50 ms) plus slack (s).
MODEL_NODE_LATENCY_S = 0.5
#: The emergency stop's release reaches the fake motors (a period plus the link) (s).
ESTOP_AT_MOTORS_S = 0.5
#: The emergency stop's zero command is published by the service itself (s).
ESTOP_PUBLISH_S = 0.1
#: Reading -> command delay: a few ms in the reading's callback, ~25 ms on the timer (s).
TRIGGER_DELAY_SPLIT_S = 0.010
#: Wall-clock stamps of now (device time would be off by far more) (s).
STAMP_LAG_MAX_S = 2.0
#: The simulator's stamps are the wall clock (s).
SIM_STAMP_LAG_S = 1.0
#: A message period over a few seconds on a loaded machine (timer jitter, late wake-ups).
PERIOD_REL = 0.2
#: The driver's 2 s of tensions hold at least this fraction of the nominal count.
DRIVER_STREAM_FRACTION_MIN = 0.7
#: The simulator's 100 Hz over the wall clock on a loaded machine (Hz): lower ...
SIM_RATE_MIN_HZ = 60.0
#: ... upper bound.
SIM_RATE_MAX_HZ = 130.0
#: /clock at time_scale 3 against the wall clock: a starved machine lags (never ahead) ...
FAST_SIM_RATIO_MIN = 1.2
#: ... and never more than 3x plus the measurement's granularity.
FAST_SIM_RATIO_MAX = 3.2
#: The setpoints' 20 Hz as `tdcr status` measures it over 1.5 s (Hz).
SETPOINT_RATE_MIN_HZ = 5.0
#: The softening node's per-tendon rate limit, checked on its own stamps: a 5 % margin ...
RATE_LIMIT_SLACK = 1.05
#: ... and a floor on the stamp spacing (two setpoints stamped in the same ms) (s).
STAMP_FLOOR_S = 1e-3
#: The emulated MCU's millis() against time.monotonic(): lower ...
HARNESS_TIME_RATIO_MIN = 0.9
#: ... upper bound.
HARNESS_TIME_RATIO_MAX = 1.1
#: ADC frames of the emulated MCU in 2 s at 100 Hz (a loaded machine: 75 %).
HARNESS_ADC_FRAMES_MIN = 150
#: ADC frames of the fake Arduino in 1 s at 200 Hz: lower ...
FAKE_ADC_FRAMES_MIN = 150
#: ... upper bound (a frame or a few read late from the previous second).
FAKE_ADC_FRAMES_MAX = 230
#: The recorder's bag holds at least this fraction of the nominal counts (timers, noisy VM).
RECORDED_FRACTION_MIN = 0.66
#: A replay at twice the speed spans half the bag: relative ...
REPLAY_SPAN_REL = 0.3
#: ... and absolute (s) bounds (start-up and discovery of the replay).
REPLAY_SPAN_ABS_S = 0.3
#: The rig's bag over 60 s holds at least this fraction of the nominal counts.
BAG_FRACTION_MIN = 0.9
#: The span both the bag and the subscriber heard, as a fraction of the nominal counts.
COMMON_WINDOW_FRACTION_MIN = 0.8
#: Best effort (sensor QoS): samples missed on either side, as a fraction.
BEST_EFFORT_LOSS_MAX = 0.001
