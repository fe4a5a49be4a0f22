# ltsc on a real ROS 2 Jazzy install (Ubuntu 24.04 + apt), built with colcon.
#   docker build -f docker/Dockerfile -t ltsc .
#   docker run --rm -it --net=host ltsc ros2 launch ltsc_control ltsc.launch.py
# (No Docker engine runs on the project's CI machines; this file is for users' machines.)
FROM ros:jazzy-ros-base

RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-scipy python3-numba python3-yaml ros-jazzy-pinocchio \
        ros-jazzy-rmw-fastrtps-cpp ros-jazzy-robot-state-publisher \
    && rm -rf /var/lib/apt/lists/*
# Pure-Python extras with no apt package on Ubuntu 24.04.
RUN pip3 install --break-system-packages rosbags==0.11.9 viser==1.1.1

WORKDIR /ws/src/ltsc
COPY ltsc_msgs ltsc_msgs
COPY ltsc_control ltsc_control
COPY ltsc_ftsensor_sim ltsc_ftsensor_sim
COPY ltsc_gui_bridge ltsc_gui_bridge
WORKDIR /ws
RUN . /opt/ros/jazzy/setup.sh && colcon build --symlink-install

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "ltsc_control", "ltsc.launch.py"]
