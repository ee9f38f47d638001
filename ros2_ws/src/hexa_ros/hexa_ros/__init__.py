"""ROS 2 glue shared by every hexa node (the only package besides *_node.py allowed to import rclpy)."""
