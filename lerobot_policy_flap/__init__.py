import lerobot_flap  # noqa: F401  (LeRobot's plugin discovery imports this module; it registers FLAP)
