"""Softening planner of the planar TDCR stack: stiffness curves, feasibility, ramps, nodes."""
