"""Names a user picks from (robot file, command line), in a module without heavy imports."""

FORCE_METHODS = ("nearest-feasible", "closed-form")
OBJECTIVES = ("any", "tension-margin", "eigenvalue-margin")
KINDS = ("minimal-stable", "stable")  # workspace criteria (Eqs. 17, 16)
