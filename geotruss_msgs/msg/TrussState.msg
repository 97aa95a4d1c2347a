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

std_msgs/Header header             # stamp: sample time (sim time under use_sim_time); frame_id: world (sim) or odom (robot)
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

# --- where each field group comes from, and whether it can be used ---------------------------
# A group whose source is SOURCE_NONE is not provided (its values are placeholders, never data);
# a hardware state flags every estimate it could not make invalid instead of sending zeros.
uint8 SOURCE_NONE = 0        # not provided
uint8 SOURCE_SIMULATED = 1   # the simulator's state (exact, or with the sim's noise model)
uint8 SOURCE_MEASURED = 2    # read from the module sensors over CAN
uint8 SOURCE_ESTIMATED = 3   # inferred by the state estimator from the measured fields
uint8 source_shape                 # lengths, rates, forces, wheel_speeds
uint8 source_pose                  # nodes (in header.frame_id) and pose
uint8 source_contacts              # wheel_contact, wheel_surface, phase
uint8 source_loads                 # wheel_normal_forces, axle_loads, load_chi2
uint8 source_tangential            # wheel_rolling_forces, wheel_lateral_forces
bool pose_valid                    # pose and nodes usable (z, roll, pitch fixed by contacts)
bool loads_valid                   # member forces consistent with the truss model (chi^2 gate)
bool[4] wheel_valid                # per wheel: contact flag, surface and force usable
uint8 load_dof                     # degrees of freedom of load_chi2 (0: no test made)
geometry_msgs/PoseWithCovariance pose  # base_link in header.frame_id (REP-105 odom on the robot);
                                   # covariance row-major over x y z [m], rotation vector [rad]
float64 load_chi2                  # weighted residual of the member forces against the model [-]
float64[4] wheel_rolling_forces    # contact force along each wheel's rolling direction [N]
float64[4] wheel_lateral_forces    # contact force along each wheel's axle [N]
