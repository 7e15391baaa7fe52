# State of the softening node.

std_msgs/Header header
SofteningCommand command                # the command in force (the last accepted one)
bool active                             # setpoints are being published
float64 tension_1                       # N, current setpoint of tendon 1
float64 tension_2                       # N, current setpoint of tendon 2
float64 total_tension                   # N, T_d of the setpoints
float64 predicted_stiffness             # N/m, model stiffness along the command's direction
float64 predicted_stiffness_xx          # N/m, K_xx (force along x0) of the commanded configuration
float64 predicted_stiffness_yy          # N/m, K_yy (force along y0) of the commanded configuration
float64 stability_margin                # N, T_BP - T_d
float64 total_tension_limit             # N, the upper limit on T_d in force (margin x T_BP)
string limit_source                     # where the margin comes from: the controller followed
                                        # live, or the node's own parameters (standalone)
string message                          # why the last command was rejected, how a new limit
                                        # changed the active command, or "ok"
