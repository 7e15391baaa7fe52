# Command of the buckling-based active softening (Sec. V.B): hold the tip angle theta_d and
# set the tip stiffness through the total tendon tension T_d.

uint8 MODE_STIFFNESS = 0                # reach `stiffness` along `stiffness_direction`
uint8 MODE_TOTAL_TENSION = 1            # use `total_tension` directly

std_msgs/Header header
float64 tip_angle                       # rad, theta_d (from y0, counterclockwise)
uint8 mode                              # MODE_STIFFNESS or MODE_TOTAL_TENSION
float64 stiffness                       # N/m, desired tip stiffness (MODE_STIFFNESS)
float64 stiffness_direction             # rad, direction of the stiffness in tdcr_base
                                        # (0: K_xx along x0, pi/2: K_yy along y0)
float64 total_tension                   # N, T_d = T1 + T2 (MODE_TOTAL_TENSION)
