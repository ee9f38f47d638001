"""CNC control: set-point interpolators, the path follower and the axis servos, and their nodes."""
