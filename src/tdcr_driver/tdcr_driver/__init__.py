"""Hardware side of the planar TDCR stack: serial protocol, links, tension control, nodes."""
