# The whole pose library, published on every change.
std_msgs/Header header
RecordedPose[] records
