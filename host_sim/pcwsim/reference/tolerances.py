"""float32 (C core) vs float64 (this reference) tolerances, written once.

Used by tests/python/test_core_vs_reference.py and written into the golden-vector header
(pcwsim.reference.vectors) for the cmocka and QEMU Cortex-M4 tests. float32 carries 24 bits
(eps 6e-8); each constant is about 10x the worst error measured over 3000 random
configurations on the host, relative to the largest entry of the compared quantity (plus the
stated floor, in the quantity's unit).
"""

TOL_KIN = 1e-5       # J_I, J_F, A, B, joint rates: trig and one 3x3 solve (measured max 1.2e-6)
TOL_DYN = 1e-5       # Lambda*, M_i, body Jacobians (measured 1.6e-7; entries span 0.5..130)
TOL_CHAIN = 1e-4     # the chain route J_i^-T M_i J_i^-1: det J_i = b r = 1.1e-3 costs ~3 digits
TOL_EQ14 = 1e-3     # Eq. 14 bound: the chain route plus the 2x2 Gram inverse of its pseudo-inverse
TOL_MU = 2e-4        # mu*, F_res: sums of body terms that cancel, and tanh(v / eps) multiplies
FLOOR_MU = 1.0       # rate errors by 1/eps; relative to (largest entry + FLOOR_MU N) (2e-5 seen)
ATOL_FRES = 0.1      # N, added for F_res / F_comp / F*: where sigma_dot ~ 0 by cancellation, the
                     # smooth sign's slope M_T / eps_twist (115 N m per rad/s, x12 through J_I,phi)
                     # meets float32 rate errors of ~1e-5 rad/s (0.03 N seen in 4000 cases)
TOL_DIST = 1e-5      # gamma without limits (measured 1e-6)
TOL_EXACT = 2e-4     # exact allocation (clear cases): G relative to max |G| (measured ~1e-5)
TOL_PER_COND = 1e-5  # gamma with limits: the error grows with cond(N_S N_S^T) (1.7e-6 * cond seen)
COND_MAX = 1e4       # beyond this, float32 redistribution results are not comparable by value
BRANCH_MARGIN = 1e-4 # |G_j| within this fraction of T_lim_j may be judged either way in float32
PIVOT_BAND = 10.0    # Cholesky pivot ratios within this factor of the tolerance: either way
DET_BAND = 10.0      # Eq. 28 normalised determinants within this factor of eq28_tol: either way
TOL_TRAJ = 5e-5      # trajectory, relative to each quantity's peak: the expanded polynomial's
                     # coefficients (up to 8400) cancel in float32 near the ends
TOL_UTIL = 2e-3      # planner check utilisation: 129 checks after ~1e3 float32 RK steps of phi
TOL_PLAN = 0.025     # planned duration, relative: both bisect to 1 %, a verdict may flip once
