# An equilibrium configuration of the planar TDCR (forward or inverse statics).
# Frame tdcr_base (the paper's R0): origin at the backbone base, y0 along the backbone at rest
# (base -> tip), x0 towards tendon 1's holes, z out of the plane. theta is measured from y0,
# counterclockwise positive; pulling tendon 1 bends the robot towards +x0 (theta(L) < 0).

std_msgs/Header header                  # stamp of the solve, frame_id "tdcr_base"
float64 tension_1                       # N, tension of tendon 1 at the base (>= 0)
float64 tension_2                       # N, tension of tendon 2 at the base (>= 0)
geometry_msgs/Vector3 tip_force         # N, force applied to the tip, base frame (z unused)

geometry_msgs/Pose tip                  # m; orientation = rotation by theta(L) about z
float64 tip_angle                       # rad, theta(L)

float64[] arc_length                    # m, s of the backbone samples (0 .. L)
geometry_msgs/Point[] backbone          # m, p(s) in tdcr_base (z = 0)
float64[] theta                         # rad, theta(s)
float64[] curvature                     # 1/m, u(s)

float64[] internal_force_x              # N, internal force n_x per subsegment (base frame)
float64[] internal_force_y              # N, internal force n_y per subsegment (base frame)
float64[] segment_tension_1             # N, tendon 1 tension along each subsegment (friction)
float64[] segment_tension_2             # N, tendon 2 tension along each subsegment (friction)
float64[] shooting_state                # [u (1/m), n_x (N), n_y (N)] per subsegment: a warm start

bool stability_evaluated                # true if `stable` holds the criterion's verdict
bool stable                             # elastic stability criterion, eqs. (9)-(11)
bool hole_collision                     # tendon holes of consecutive disks collide
float64 residual                        # N, scaled max-norm of the shooting residual
uint32 iterations                       # Newton iterations
