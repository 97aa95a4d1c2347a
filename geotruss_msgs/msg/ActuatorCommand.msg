# Command to all 25 actuators, sent by the controller at 50 Hz.
std_msgs/Header header        # stamp: time the command was computed
float64[21] member_rates      # member length rate set-points [m/s], |rate| <= 0.0065
float64[4] wheel_speeds       # wheel speed set-points [rad/s], |speed| <= 4.034; order FL FR RL RR
bool stop                     # true: hold every member and stop every wheel (rates ignored)
