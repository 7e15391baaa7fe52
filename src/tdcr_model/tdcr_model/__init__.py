"""tdcr_model: statics, elastic stability, critical forces and tip stiffness of planar
tendon-driven continuum robots (the pure numerical core; no ROS imports).

Frames and signs (see :mod:`tdcr_model.design` and the README): x0 towards tendon 1's holes,
y0 along the backbone at rest from base to tip, theta from y0 counterclockwise; pulling tendon 1
bends the robot towards +x0 (theta(L) < 0); the tip force is the force applied to the tip,
f_e = F_e [cos phi, sin phi], phi = -pi/2 compressive.

Modules: ``design`` (RobotDesign, presets), ``rod`` (subsegment integration), ``shooting``
(residual and exact Jacobian), ``newton`` (Newton solver, load ramp), ``statics``
(forward/inverse statics), ``stability`` (eqs. (9)-(11)), ``critical`` (T_BP), ``stiffness``
(Sec. V.A), ``cli`` (``tdcr-model``).
"""

__version__ = "0.1.0"
