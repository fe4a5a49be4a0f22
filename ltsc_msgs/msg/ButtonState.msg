# Handle button states.
std_msgs/Header header
bool red_pressed
bool green_pressed
uint32 red_presses
uint32 green_presses
