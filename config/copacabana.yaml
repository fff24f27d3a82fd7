# Reference robot: COPacabana-like CDPR of Trautwein et al. (2024), Sec. 5.
# Global frame K0 at the bottom-left frame corner, x along the 5.4 m edge, y along the 4.0 m
# edge, z up (REP 103). All lengths in m, forces in N, masses in kg, moduli in Pa.
name: copacabana
gravity: [0.0, 0.0, -9.81]          # m/s^2, in K0
frame:
  # Frame anchors A (Eq. 5), 1-based, clockwise seen from above starting at the origin.
  anchors:
    1:  [0.0, 0.0, 0.0]
    2:  [0.0, 2.0, 0.0]
    3:  [0.0, 4.0, 0.0]
    4:  [2.7, 4.0, 0.0]
    5:  [5.4, 4.0, 0.0]
    6:  [5.4, 2.0, 0.0]
    7:  [5.4, 0.0, 0.0]
    8:  [2.7, 0.0, 0.0]
    9:  [0.0, 0.0, 3.66]
    10: [0.0, 2.0, 3.66]
    11: [0.0, 4.0, 3.66]
    12: [2.7, 4.0, 3.66]
    13: [5.4, 4.0, 3.66]
    14: [5.4, 2.0, 3.66]
    15: [5.4, 0.0, 3.66]
    16: [2.7, 0.0, 3.66]
    17: [0.0, 0.0, 1.83]
    18: [0.0, 4.0, 1.83]
    19: [5.4, 4.0, 1.83]
    20: [5.4, 0.0, 1.83]
  # Box that bounds every pose (platform centre); default: bounding box of the anchors.
  bounds:
    min: [0.0, 0.0, 0.0]
    max: [5.4, 4.0, 3.66]
platform:
  mass: 20.0                        # kg
  center_of_mass: [0.0, 0.0, 0.0]   # m, in the platform frame KP
  # Platform anchors B (Eq. 5) in KP: box 0.8 x 0.7 x 0.3 m, 1-4 on top, 5-8 below.
  anchors:
    1: [-0.4, -0.35, 0.15]
    2: [-0.4, 0.35, 0.15]
    3: [0.4, 0.35, 0.15]
    4: [0.4, -0.35, 0.15]
    5: [-0.4, -0.35, -0.15]
    6: [-0.4, 0.35, -0.15]
    7: [0.4, 0.35, -0.15]
    8: [0.4, -0.35, -0.15]
cables:
  force_min: 5.0                    # N
  force_max: 1600.0                 # N
  youngs_modulus: 9.0e+10           # Pa (6 mm Dyneema); k_i = E*A/l_i
  diameter: 0.006                   # m
  max_cables: 12                    # m_max: winches available (paper's experiment 1)
criterion:
  # Tension distribution: "nearest-feasible" (default) = the tensions in [f_min, f_max]
  # nearest to reference_tension that balance the wrench; "closed-form" = the paper's
  # closed form (Eq. 11, Pott et al.) with the SVD reduction, reproducible but may fail
  # where feasible tensions exist.
  force_method: nearest-feasible
  reference_tension: 802.5          # N; (f_min + f_max)/2, the closed form's f_m
  rank_tolerance: 1.0e-9            # singular value s counts when s > tol * s_max (Eq. 10)
  eigenvalue_tolerance: 1.0e-9      # |lambda| <= tol * max|lambda| counts as zero (Eqs. 13-15)
planner:
  objective: tension-margin         # any | tension-margin | eigenvalue-margin (weakest step maximised)
  path_spacing: 0.01                # m: a move is checked at poses at most this far apart
  one_cable_per_frame_anchor: true  # no state uses a frame anchor twice (one winch per pulley)
  seed: 0                           # tie-breaking of the transition heuristic (Eq. 26)
  max_transition_candidates: 16     # tie-break variants of C_tra tried
  max_transition_depth: 2           # recursive path splits with further transition configurations
  auto_pose_spacing: 0.1            # m: grid of candidate reconfiguration poses (--auto-pose)
  auto_pose_radius: 0.3             # m: reach of that grid around the straight path
  auto_pose_candidates: 16          # grid poses tried per reconfiguration pose (best ranked first)
  auto_pose_keep: 3                 # poses with a sequence kept per reconfiguration pose
  budget_s: 8.0                     # s: wall time of one planning call before it gives up (--budget-s)
  budget_evaluations: 300000        # criterion evaluations of one call; bounds memory too (--budget-evaluations)
