"""The simulated winch cell: the platform's equilibrium (:mod:`.plant`), the winches
(:mod:`.winch_sim`), a cell that differs from its robot file (:mod:`.model_error`), the
set-points and checks of the closed loop (:mod:`.setpoints`), the execution's state machine
(:mod:`.execution`) and its supervision (:mod:`.supervision`)."""
