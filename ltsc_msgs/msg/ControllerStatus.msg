# Controller status, published at >= 50 Hz.
uint8 NULL_SPACE=0
uint8 NAIVE=1
uint8 LEARNED=2
std_msgs/Header header
uint8 mode
bool task_space              # false while in null space control
bool joint_limit             # a joint command was clamped at a position or velocity limit
bool workspace_limit         # tip motion outward of the workspace region was removed
bool null_space_limit        # null-space reshaping stopped at a joint limit
uint32 recorded_count        # records the controller's learned law uses
bool target_reached          # tip within tolerance of the scenario target
bool in_collision            # arm or endoscope intersects an obstacle sphere
bool input_stale             # no fresh handle/wrench within the watchdog time
uint64 rejected_wrenches     # non-finite or malformed wrench messages dropped since start
uint64 cycles                # control cycles since start
float64 loop_rate_hz         # achieved rate over the last statistics window
float64 period_p50_ms
float64 period_p99_ms
float64 period_max_ms
uint64 overruns              # periods longer than the overrun threshold since start
string scenario
string message
