"""Pure sensor layer of the handle simulator: no rclpy import."""
