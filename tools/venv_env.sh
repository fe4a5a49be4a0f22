# Source with the venv folder as argument: makes the venv a ROS prefix for cmake/colcon.
# (Python processes need none of this: the ros-wheels-bootstrapper .pth sets their paths.)
_venv=$(cd "${1:-.venv}" && pwd)
export PATH="$_venv/bin:$PATH"
export CMAKE_PREFIX_PATH="$_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export AMENT_PREFIX_PATH="$_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
_libs=$(find "$_venv/lib/python3.11/site-packages" -maxdepth 1 -type d -name 'ros_*.libs' -printf '%p:' 2>/dev/null)
export LD_LIBRARY_PATH="$_venv/lib:${_libs}${LD_LIBRARY_PATH:-}"
unset _venv _libs
