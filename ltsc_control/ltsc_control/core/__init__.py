"""The algorithm layer of ltsc: plain Python, numpy and pinocchio; never imports rclpy."""
