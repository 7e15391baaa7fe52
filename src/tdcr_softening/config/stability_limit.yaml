# The one stability limit of the stack (issue 7): the tension controller's setpoint guard and
# the softening node's upper limit on T_d = T1 + T2 read the same values from this file
# (tdcr_rig and the launch files pass it to both nodes). The softening node also follows the
# controller's live values, so `set_parameters` on the controller changes both.
/**:
  ros__parameters:
    limits:
      critical_margin: 0.95        # T_d <= margin x T_BP, T_BP = EI pi^2 / (L/n)^2, eq. (13) (-)
    allow_beyond_critical: false   # beyond margin x T_BP only when true for both nodes
