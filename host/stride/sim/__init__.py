"""The MuJoCo simulation: the world built from a robot description, the servo backend that
lets the mock Dynamixel bus drive it, scenarios, and the lockstep runner."""
