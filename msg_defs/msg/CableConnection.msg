# One cable connection of a reconfigurable CDPR: a cable running from a frame anchor
# (fixed on the robot frame, global frame K0) to a platform anchor (on the platform, frame KP).
# Anchor ids are 1-based and numbered as in the robot model (YAML files in config/); written "a:b"
# (frame anchor : platform anchor) on the command line.

# Id value meaning "no anchor" (e.g. the cable of a START or MOVE step, a detached winch).
uint16 ANCHOR_NONE = 0

uint16 frame_anchor     # frame anchor id, 1-based (ANCHOR_NONE = unset)
uint16 platform_anchor  # platform anchor id, 1-based (ANCHOR_NONE = unset)
