"""The ROS 2 edge: thin rclpy nodes over the library (nothing below this package imports ROS)."""
