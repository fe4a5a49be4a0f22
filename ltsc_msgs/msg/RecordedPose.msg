# One record of the pose library: tip pose (base frame) and joint configuration.
geometry_msgs/Pose pose          # endoscope tip in the robot base frame (m, unit quaternion)
string[] joint_names
float64[] joint_positions        # rad, same order as joint_names
builtin_interfaces/Time stamp    # when it was recorded
