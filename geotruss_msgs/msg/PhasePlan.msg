# One contact-semantic phase of a step plan.
string name                         # P1_front_right_seating | P2_front_left_seating | P3_edge_clearance | P4_rear_recovery | restoration
uint8 contact_phase                 # TrussState.PHASE_* that holds at the phase endpoint
string method                       # "projected" | "recomputed" | "source"
string reason                       # why it was recomputed (failed condition and margin), empty when projected
TrussConfiguration endpoint         # closed configuration at the end of the phase
TrussConfiguration[] knots          # continuation knots gamma_k(s), s in (0, 1], the last equals the endpoint
float64[] knot_progress             # semantic progress s of each knot, in (0, 1]
uint8[] knot_surfaces               # TrussState.SURFACE_* under wheels FL FR RL RR, 4 per knot
                                    # (SURFACE_NONE = lifted); empty = the planner's standard sequence
float64 min_load_multiplier         # min beta* over the endpoint and knots [-]
float64 min_stroke_reserve          # min distance to a stroke limit over the endpoint and knots [m]
