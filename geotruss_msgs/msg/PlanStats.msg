# Solver accounting for one plan synthesis method (ours, or full recomputation).
bool computed                      # false: this method was not run for this plan
uint32 objective_evaluations       # NLP objective evaluations (IPOPT n_call_nlp_f), summed over phases
uint32 constraint_evaluations      # NLP constraint evaluations (n_call_nlp_g)
uint32 jacobian_evaluations        # constraint Jacobian evaluations (n_call_nlp_jac_g)
uint32 iterations                  # solver iterations, summed over phases
float64 synthesis_time_s           # wall time of the whole synthesis [s]
