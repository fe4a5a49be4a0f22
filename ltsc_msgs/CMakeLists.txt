cmake_minimum_required(VERSION 3.16)
project(ltsc_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ButtonState.msg"
  "msg/ControllerStatus.msg"
  "msg/RecordedPose.msg"
  "msg/RecordedPoseArray.msg"
  "srv/AddRecord.srv"
  "srv/LoadScenario.srv"
  "srv/PosesFile.srv"
  "srv/PressButton.srv"
  "srv/RecordPose.srv"
  "srv/SetConfiguration.srv"
  "srv/SetMode.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# The ROS wheels from the Python package index export include directories of the
# machine that built them (e.g. /opt/python/cp311-cp311/include/python3.11), which
# makes the generate step fail with "includes non-existent path". Drop entries that
# do not exist; on a normal ROS install every entry exists and nothing changes.
function(ltsc_drop_missing_include_dirs)
  get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs)
      set(_kept "")
      foreach(_dir IN LISTS _dirs)
        if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
          list(APPEND _kept "${_dir}")
        endif()
      endforeach()
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endforeach()
endfunction()
ltsc_drop_missing_include_dirs()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
