# A complete step plan: five phases, the 21x4 primitives, and how it was synthesised.
std_msgs/Header header
float64 source_height                # step height of the source solve H0 [m]
float64 target_height                # step height this plan is for H [m]
float64 step_distance                # x of the step wall in the world frame [m]
float64 member_force_limit           # member axial force limit used in beta* [N]
float64 friction                     # Coulomb friction coefficient used in beta* [-]
TrussConfiguration nominal           # nominal morphology l_nom on flat ground (start and restoration target)
PhasePlan[] phases                   # in order: P1, P2, P3, P4, restoration
float64[84] primitives               # B = [b1 b2 b3 b4], 21x4, row-major (member i, primitive k at 4*i+k) [m]
PlanStats primitive_stats            # our method (projection + partial recomputation)
PlanStats full_stats                 # full recomputation baseline (computed=false when not compared)
string cache_key                     # key of this plan in the planner's cache
