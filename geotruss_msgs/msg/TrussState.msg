# Measured (hardware) or simulated state of the truss, published at the control rate.
uint8 PHASE_GROUND = 0       # all wheels on the ground
uint8 PHASE_FRONT_WALL = 1   # front wheels on the step wall
uint8 PHASE_FRONT_TOP = 2    # front wheels on the step top, rear on the ground
uint8 PHASE_REAR_WALL = 3    # rear wheels on the step wall
uint8 PHASE_TOP = 4          # all wheels on the step top
uint8 PHASE_UNKNOWN = 255    # contact state could not be classified

uint8 SURFACE_NONE = 0
uint8 SURFACE_GROUND = 1
uint8 SURFACE_WALL = 2
uint8 SURFACE_TOP = 3

std_msgs/Header header             # stamp: sample time (sim time under use_sim_time); frame_id: world frame
geometry_msgs/Point[9] nodes       # node centre positions [m], order FL FR FT ML MR MB RL RR RT
float64[21] lengths                # member pin-to-pin lengths [m]
float64[21] rates                  # member length rates [m/s], + extends
float64[21] forces                 # member axial forces [N], + tension, - compression
float64[4] wheel_speeds            # wheel angular speeds [rad/s], + rolls forward; order FL FR RL RR
bool[4] wheel_contact              # wheel touches any surface
uint8[4] wheel_surface             # SURFACE_* the wheel touches (highest-priority one when several)
float64[4] wheel_normal_forces     # contact normal force on each wheel [N]
float64[2] axle_loads              # summed wheel normal forces, front axle then rear axle [N]
uint8 phase                        # PHASE_* classified from the wheel contacts
