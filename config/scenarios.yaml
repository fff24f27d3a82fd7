# Reconfiguration scenarios for config/copacabana.yaml (paper Sec. 5, Eq. 27).
# Cables are [frame anchor, platform anchor]; positions in m in K0; orientations (x, y, z, w).
# The poses are the reconfiguration poses y_init and y_fin (the platform starts at y_init in
# `initial` and ends at y_fin in `final`); max_cables is m_max, the winches available.
scenarios:
  experiment_1:
    description: "Paper Sec. 5.1, Fig. 5: 12 available cables"
    initial: [[1, 1], [3, 2], [4, 3], [8, 4], [9, 5], [11, 6], [12, 7], [16, 8]]
    final: [[8, 1], [4, 2], [5, 3], [7, 4], [16, 5], [12, 6], [13, 7], [15, 8]]
    initial_pose: {position: [1.35, 2.0, 1.83], orientation: [0.0, 0.0, 0.0, 1.0]}
    final_pose: {position: [4.05, 2.0, 1.83], orientation: [0.0, 0.0, 0.0, 1.0]}
    max_cables: 12
  experiment_2:
    description: "Paper Sec. 5.2, Fig. 6: 8 available cables"
    initial: [[1, 1], [3, 2], [4, 3], [8, 4], [9, 5], [11, 6], [12, 7], [16, 8]]
    final: [[8, 1], [4, 2], [5, 3], [7, 4], [16, 5], [12, 6], [13, 7], [15, 8]]
    initial_pose: {position: [1.35, 2.0, 1.83], orientation: [0.0, 0.0, 0.0, 1.0]}
    final_pose: {position: [4.05, 2.0, 1.83], orientation: [0.0, 0.0, 0.0, 1.0]}
    max_cables: 8
