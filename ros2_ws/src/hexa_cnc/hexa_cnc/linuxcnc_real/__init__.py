"""The real LinuxCNC 2.9 as hexa's controller (issue 15, deliverable 2): a headless configuration for
the believed machine (config) and a session that runs a program through it and streams the joint
commands of every servo period (session). Pure: no rclpy."""
