"""Reference model (numpy, float64), written from docs/MATH.md: the oracle for the C core.

Modules mirror firmware/core (names and defaults reconciled with its public headers only):

    params        Params: Table I + MATH.md's modelling choices, derived Q, p, M_R, M_T, T_lim
    kinematics    J_i, A, B, J_I (closed form), J_F, slip residual, sigma_dot, SE(2) odometry
    dynamics      M_i, Lambda_i, and Lambda*, mu* body by body (13 bodies, Kane)
    ground        patch radius, F_res by virtual work (smooth signs), Eq. 11 form, F_comp
    nonslip       Eq. 12, friction circle, Eq. 13/14
    distribution  MTN, MIFDC, MIFDC_EQ28 and the redistribution of docs/ARCHITECTURE.md
    control       the operational-space step (and Workspace: the same step, preallocated)
    trajectory    7th-order point-to-point trajectory and the shortest-safe-duration planner
    tolerances    float32-vs-float64 tolerances (cross-check tests and the vector header)
    vectors       `python -m pcwsim.reference.vectors OUT.h`: golden vectors for the C tests
    testing       hypothesis strategies (dev dependency)
"""
