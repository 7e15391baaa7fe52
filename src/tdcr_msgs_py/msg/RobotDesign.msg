# Design parameters of a planar tendon-driven continuum robot (one section, two antagonistic
# tendons). All quantities in SI units.

# Length of the flexible backbone [m].
float64 length_m

# Number of spacer disks along the backbone (tendon guides) [-].
uint32 num_disks

# Distance of the tendon holes from the backbone's centre line [m].
float64 hole_distance_m

# Young's modulus of the backbone material [Pa].
float64 youngs_modulus_pa

# Second moment of area of the backbone cross-section about the bending axis [m^4].
float64 second_moment_m4

# Coulomb friction coefficient between tendon and disk holes [-].
float64 friction_coefficient
