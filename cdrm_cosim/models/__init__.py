"""Controller-side robot models (screw-theory kinematics, Newton-Euler, tension allocation)."""
