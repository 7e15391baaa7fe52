# Distance of a configuration from the critical tendon force, and its stability.

std_msgs/Header header                  # stamp of the tension measurement
float64 tension_1                       # N
float64 tension_2                       # N
float64 critical_tension                # N, T_BP = EI pi^2 / (L/n)^2, eq. (13)
float64 margin                          # N, T_BP - (T1 + T2); negative beyond T_BP
bool stable                             # the stability criterion (eqs. (9)-(11)) for the
                                        # predicted configuration, not the sign of margin
bool converged                          # false if the prediction did not converge
